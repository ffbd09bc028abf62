"""Reward phasing: the discriminator, the schedule and blend, demonstrations, and the training loop's hooks.

The trainer-level tests share one tiny pick-and-place trainer (compiled once) whose schedule reaches beta = 1
in five PPO updates (alpha 0.25, late alpha 0.125 from beta 0.75, one update per advance).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from jaxphase import distributions
from jaxphase.config import ConfigError, RewardConfig, PPOConfig, config_from_dict
from jaxphase.envs_registry import make_env
from jaxphase.onpolicy.train import make_optimizer, make_train, with_learning_rate
from jaxphase.reward import discriminator as irl
from jaxphase.reward.algorithm import DISC_FIELDS
from jaxphase.reward import schedule as phase
from jaxphase.reward.demonstrations import DemonstrationsError, collect, load, save

PICK = {"name": "fetch-pick-and-place", "reward_form": "paper", "backend": "mujoco"}


# --- the discriminator ----------------------------------------------------------------------------------
def _mlp_by_hand(params: dict, x: np.ndarray) -> np.ndarray:
    layers = sorted(params, key=lambda k: int(k.split("_")[1]))
    for i, name in enumerate(layers):
        x = x @ np.asarray(params[name]["kernel"]) + np.asarray(params[name]["bias"])
        if i < len(layers) - 1:
            x = np.maximum(x, 0.0)
    return x[..., 0]


def test_airl_reward_forms_equal_their_formulas_by_hand():
    gamma = 0.9
    disc = irl.Discriminator("airl", (8, 8), gamma)
    rng = np.random.default_rng(0)
    batch = {"obs": rng.normal(size=(6, 5)).astype(np.float32), "action": rng.normal(size=(6, 2)).astype(np.float32),
             "next_obs": rng.normal(size=(6, 5)).astype(np.float32),
             "terminal": np.array([0, 0, 1, 0, 1, 0], np.float32)}
    log_pi = rng.normal(size=(6,)).astype(np.float32)
    params = disc.init(jax.random.PRNGKey(1), jax.tree.map(lambda x: x[0], batch), log_pi[0])
    reward = np.asarray(irl.dense_reward(disc.apply(params, batch, log_pi)))

    p = params["params"]
    g = _mlp_by_hand(p["g"], batch["obs"])
    h, h_next = _mlp_by_hand(p["h"], batch["obs"]), _mlp_by_hand(p["h"], batch["next_obs"])
    f = g + gamma * (1.0 - batch["terminal"]) * h_next - h
    d = 1.0 / (1.0 + np.exp(-(f - log_pi)))
    np.testing.assert_allclose(reward, -np.log(1.0 - d), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(reward, np.log1p(np.exp(f - log_pi)), rtol=1e-5, atol=1e-6)
    # The other two forms (reward.irl_reward): the logit log D - log(1 - D), and f alone (no -log pi term).
    logit = disc.apply(params, batch, log_pi)
    np.testing.assert_allclose(np.asarray(irl.dense_reward(logit, log_pi, "logit")), np.log(d / (1.0 - d)),
                               rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(np.asarray(irl.dense_reward(logit, log_pi, "shaping")), f, rtol=1e-5, atol=1e-5)
    shifted = np.asarray(irl.dense_reward(disc.apply(params, batch, log_pi - 3.0), log_pi - 3.0, "shaping"))
    np.testing.assert_allclose(shifted, f, rtol=1e-5, atol=1e-5)  # pays nothing for a less likely action


@pytest.mark.parametrize("kind", ["airl", "gail"])
def test_discriminator_loss_falls_and_accuracy_rises_on_separable_data(kind):
    rng = np.random.default_rng(0)
    n, dim = 256, 4

    def batch(centre):
        obs = (rng.normal(size=(n, dim)) * 0.5 + centre).astype(np.float32)
        return {"obs": obs, "next_obs": obs + 0.01, "action": np.zeros((n, 2), np.float32),
                "terminal": np.zeros((n,), np.float32), "log_pi": np.zeros((n,), np.float32)}

    policy, demo = batch(-1.0), batch(1.0)
    disc = irl.Discriminator(kind, (32, 32), 0.98)
    opt = optax.adam(3e-3)
    params = disc.init(jax.random.PRNGKey(0), jax.tree.map(lambda x: x[0], policy), jnp.zeros(()))
    state = opt.init(params)
    step = jax.jit(lambda prm, st: irl.update(disc, opt, prm, st, policy, demo))
    _, _, first = step(params, state)
    for _ in range(150):
        params, state, met = step(params, state)
    assert float(met["disc_loss"]) < 0.2 * float(first["disc_loss"])
    assert float(met["disc_acc_policy"]) > 0.97 and float(met["disc_acc_demo"]) > 0.97
    assert float(first["disc_acc_policy"]) + float(first["disc_acc_demo"]) < 1.9  # it had something to learn


def _uniform_transitions(env, spec, episodes: int, key) -> dict:
    """Transitions of uniformly random actions (log pi of the uniform policy is the same constant everywhere)."""

    def episode(k):
        k0, k1 = jax.random.split(k)

        def step(s, kk):
            a = jax.random.uniform(kk, (spec.size,), minval=-1.0, maxval=1.0)
            nxt = env.step(s, a)
            return nxt, {"obs": s.obs, "action": a, "next_obs": nxt.obs, "terminal": jnp.zeros(())}

        return jax.lax.scan(step, env.reset(k0), jax.random.split(k1, env.horizon))[1]

    out = jax.jit(jax.vmap(episode))(jax.random.split(key, episodes))
    return jax.tree.map(lambda x: np.asarray(x).reshape((-1,) + x.shape[2:]), out)


def test_dense_reward_ranks_held_out_demonstrations_above_random_play():
    env, spec = make_env(config_from_dict({"env": PICK}).env)
    demos = collect(env, spec, "fetch-pick-and-place", 24, env.horizon, jax.random.PRNGKey(0))
    rand = _uniform_transitions(env, spec, 24, jax.random.PRNGKey(1))
    fields = ("obs", "action", "next_obs", "terminal")
    d = {k: getattr(demos, k) for k in fields}
    train_n = 16 * env.horizon  # episodes 0..15 train, 16..23 held out
    split = lambda b, part: {k: (v[:train_n] if part == 0 else v[train_n:]) for k, v in b.items()}
    mean = d["obs"][:train_n].mean(0)
    std = d["obs"][:train_n].std(0) + 1e-3
    norm = lambda b: {**b, "obs": (b["obs"] - mean) / std, "next_obs": (b["next_obs"] - mean) / std,
                      "log_pi": np.zeros(len(b["obs"]), np.float32)}
    as_jax = lambda b: jax.tree.map(jnp.asarray, b)
    d_train, d_test = as_jax(norm(split(d, 0))), as_jax(norm(split(d, 1)))
    r_train, r_test = as_jax(norm(split(rand, 0))), as_jax(norm(split(rand, 1)))

    disc = irl.Discriminator("airl", (128, 128), 0.98)
    opt = optax.adam(3e-4)
    params = disc.init(jax.random.PRNGKey(2), jax.tree.map(lambda x: x[0], d_train), jnp.zeros(()))
    state = opt.init(params)

    @jax.jit
    def epoch(params, state, key):
        perm_d = jax.random.permutation(key, train_n).reshape(8, -1)
        perm_r = jax.random.permutation(jax.random.fold_in(key, 1), train_n).reshape(8, -1)

        def step(c, idx):
            prm, st = c
            prm, st, met = irl.update(disc, opt, prm, st, jax.tree.map(lambda x: x[idx[1]], r_train),
                                      jax.tree.map(lambda x: x[idx[0]], d_train))
            return (prm, st), met

        return jax.lax.scan(step, (params, state), (perm_d, perm_r))

    for i in range(25):  # 200 gradient steps: "a short while"
        (params, state), _ = epoch(params, state, jax.random.PRNGKey(10 + i))
    r_demo = np.asarray(irl.dense_reward(disc.apply(params, d_test, d_test["log_pi"])))
    r_rand = np.asarray(irl.dense_reward(disc.apply(params, r_test, r_test["log_pi"])))
    # AUC: the chance that a held-out demo transition gets more dense reward than a held-out random one.
    sub = np.random.default_rng(0).choice(len(r_rand), 2000)
    auc = np.mean(r_demo[:, None] > r_rand[None, sub])
    assert auc > 0.9, auc
    assert r_demo.mean() > 2.0 * r_rand.mean()


# --- the schedule and the blend -------------------------------------------------------------------------
def _run_schedule(cfg: RewardConfig, updates: int) -> list[float]:
    state, betas = phase.init_phase(), []
    advance = jax.jit(lambda s: phase.advance(s, cfg))
    for _ in range(updates):
        state = advance(state)
        betas.append(float(phase.beta(state, cfg)))
    return betas


def test_w_goes_from_one_to_zero_in_the_configured_steps():
    cfg = RewardConfig(alpha=0.25, update_every=3, late_phase=False)
    betas = _run_schedule(cfg, 15)
    expect = [min(1.0, 0.25 * ((k + 1) // 3)) for k in range(15)]
    assert betas == expect
    assert float(phase.weight(phase.init_phase(), cfg)) == 1.0
    assert 1.0 - betas[11] == 0.0 and betas[-1] == 1.0  # w = 0 after 12 updates, and stays


def test_late_phase_switches_alpha_learning_rate_and_entropy_at_beta_075():
    cfg = RewardConfig(alpha=0.25, update_every=1, late_phase=True, late_beta=0.75, late_alpha=0.125,
                       late_learning_rate=7e-5, late_ent_coef=0.001)
    ppo = PPOConfig(learning_rate=3e-4, ent_coef=0.005)
    assert _run_schedule(cfg, 6) == [0.25, 0.5, 0.75, 0.875, 1.0, 1.0]
    # The paper's numbers: 50 steps of 0.015 land on 0.75 exactly, then 0.001 per step.
    paper = RewardConfig()
    s = phase.RewardPhase(updates=jnp.array(0), early=jnp.array(50), late=jnp.array(0))
    assert bool(phase.in_late_phase(s, paper))
    s49 = s.replace(early=jnp.array(49))
    assert not bool(phase.in_late_phase(s49, paper))
    after = phase.advance(s.replace(updates=jnp.array(199)), paper)
    assert int(after.early) == 50 and int(after.late) == 1
    np.testing.assert_allclose(float(phase.beta(after, paper)), 0.751, atol=1e-6)
    for early, lr, ent in ((2, 3e-4, 0.005), (3, 7e-5, 0.001)):
        h = phase.hyperparameters(phase.RewardPhase(jnp.array(0), jnp.array(early), jnp.array(0)), cfg, ppo)
        np.testing.assert_allclose([float(h["learning_rate"]), float(h["ent_coef"])], [lr, ent], rtol=1e-6)
    off = RewardConfig(alpha=0.25, late_phase=False)
    h = phase.hyperparameters(phase.RewardPhase(jnp.array(0), jnp.array(3), jnp.array(0)), off, ppo)
    np.testing.assert_allclose(float(h["learning_rate"]), 3e-4, rtol=1e-6)


def test_blend_v1_scales_and_v2_gives_the_dense_reward_with_frequency_w():
    target = jnp.zeros((200_000,))
    dense = jnp.full((200_000,), 2.0)
    np.testing.assert_allclose(np.asarray(phase.blend(target + 1.0, dense, 0.3, "constant", jax.random.PRNGKey(0))),
                               1.6, rtol=1e-6)
    v2 = np.asarray(phase.blend(target, dense, jnp.asarray(0.3), "random", jax.random.PRNGKey(0)))
    assert set(np.unique(v2)) == {0.0, 2.0}  # full weight or nothing
    share = (v2 > 0).mean()
    assert abs(share - 0.3) < 4 * math.sqrt(0.3 * 0.7 / v2.size)
    assert np.all(np.asarray(phase.blend(target, dense, jnp.asarray(0.0), "random", jax.random.PRNGKey(1))) == 0.0)


def test_injected_learning_rate_reaches_the_optimizer_update():
    cfg = config_from_dict({"ppo": {"learning_rate": 3e-4, "max_grad_norm": 100.0}})
    opt = make_optimizer(cfg)
    params = {"w": jnp.zeros((3,))}
    grads = {"w": jnp.array([0.5, -1.0, 2.0])}
    for lr in (3e-4, 7e-5):
        state = with_learning_rate(opt.init(params), jnp.asarray(lr))
        updates, _ = jax.jit(opt.update)(grads, state, params)
        # Adam's first step is lr * g / (|g| + eps): a step of lr per coordinate against the gradient.
        np.testing.assert_allclose(np.asarray(updates["w"]), -lr * np.sign(np.asarray(grads["w"])), rtol=1e-4)


# --- demonstrations -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def pick_demos():
    env, spec = make_env(config_from_dict({"env": PICK}).env)
    return env, spec, collect(env, spec, "fetch-pick-and-place", 6, env.horizon, jax.random.PRNGKey(3), 0.2, 0.0)


def test_demonstrations_are_the_rule_players_transitions(pick_demos):
    env, spec, d = pick_demos
    h = env.horizon
    assert d.size == 6 * h and d.obs.shape == (6 * h, env.observation_size) and d.action.shape == (6 * h, 4)
    obs, nxt = d.obs.reshape(6, h, -1), d.next_obs.reshape(6, h, -1)
    np.testing.assert_array_equal(nxt[:, :-1], obs[:, 1:])  # s' of step t is s of step t+1 within an episode
    assert np.all(d.terminal == 0.0)  # Fetch only times out
    # The stored log-prob is the noisy rule player's: log(1 - eps) per kept dim, log(eps / 2) per replaced one.
    per_dim = np.array([math.log(0.8), math.log(0.1)])
    allowed = np.array([a * per_dim[0] + (4 - a) * per_dim[1] for a in range(5)])
    assert np.abs(d.log_prob[:, None] - allowed[None]).min(axis=1).max() < 1e-5
    assert (np.abs(d.log_prob - 4 * per_dim[0]) < 1e-5).mean() > 0.3  # all four rule values kept: (0.8)^4 of steps
    assert np.all(np.abs(d.action) <= 1.0)
    # The rule player itself (demo_noise 0, the presets' demonstrations) ends its episodes at the goal and
    # spends about a third of the steps there (spec: 0.36 per step). With eps = 0.2 it drops the cube.
    clean = collect(env, spec, "fetch-pick-and-place", 8, h, jax.random.PRNGKey(4))
    assert clean.success.reshape(8, h)[:, -1].mean() == 1.0
    assert 0.25 < clean.success.mean() < 0.45
    assert np.all(clean.log_prob == 0.0)  # a point mass: log 1


def test_demonstrations_file_round_trip_and_mismatch_errors(pick_demos, tmp_path):
    _, _, d = pick_demos
    path = save(d, tmp_path / "demos.npz")
    back = load(path, "fetch-pick-and-place", d.obs.shape[1], 4)
    for k in ("obs", "action", "next_obs", "terminal", "log_prob", "success", "reward"):
        np.testing.assert_array_equal(getattr(back, k), getattr(d, k))
    assert back.env_id == "fetch-pick-and-place" and back.episodes == 6
    with pytest.raises(DemonstrationsError, match="recorded on env 'fetch-pick-and-place', but env.name is 'fetch-slide'"):
        load(path, "fetch-slide")
    with pytest.raises(DemonstrationsError, match=r"observations of size \(31,\), the env's are \(40,\)"):
        load(path, "fetch-pick-and-place", 40)
    with pytest.raises(DemonstrationsError, match="not found"):
        load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(DemonstrationsError, match="not a demonstrations file"):
        load(tmp_path / "junk.npz")
    # The trainer refuses a file of another env with a ConfigError (the CLI's exit code 2).
    slide = config_from_dict({"method": "reward", "env": {**PICK, "name": "fetch-slide"},
                              "reward": {"demo_file": str(path)}})
    with pytest.raises(ConfigError, match="recorded on env 'fetch-pick-and-place'"):
        make_train(slide)


# --- the training loop ----------------------------------------------------------------------------------
TINY = {"method": "reward", "env": PICK,
        "network": {"hidden": [32, 32], "shared": False},
        "ppo": {"num_envs": 8, "unroll_length": 25, "num_minibatches": 2, "update_epochs": 2, "gamma": 0.98,
                "learning_rate": 3e-4, "ent_coef": 0.005, "total_steps": 1200},
        "reward": {"demo_episodes": 4, "disc_hidden": [16, 16], "disc_minibatches": 2, "disc_epochs": 2,
                   "alpha": 0.25, "update_every": 1, "late_beta": 0.75, "late_alpha": 0.125,
                   "late_learning_rate": 7e-5, "late_ent_coef": 0.001}}


@pytest.fixture(scope="module")
def tiny_run():
    trainer = make_train(config_from_dict(TINY))
    step = jax.jit(trainer.iteration)
    states = [jax.jit(trainer.init)(jax.random.PRNGKey(0))]
    metrics = []
    for _ in range(6):
        s, m = step(states[-1])
        states.append(s)
        metrics.append(jax.device_get(m))
    return trainer, states, metrics


def test_training_phases_out_the_dense_reward_and_stops_the_discriminator_at_beta_one(tiny_run):
    trainer, states, metrics = tiny_run
    betas = [float(m["beta"]) for m in metrics]
    assert betas == [0.25, 0.5, 0.75, 0.875, 1.0, 1.0]
    w = [float(m["w"]) for m in metrics]  # the weight each rollout was relabelled with
    assert w == [1.0, 0.75, 0.5, 0.25, 0.125, 0.0]
    active = [float(m["disc_active"]) for m in metrics]
    assert active == [1.0, 1.0, 1.0, 1.0, 1.0, 0.0]
    leaves = lambda s: jax.tree.leaves(s.schedule.disc_params)
    changed = [any(not np.array_equal(a, b) for a, b in zip(leaves(states[i]), leaves(states[i + 1])))
               for i in range(6)]
    assert changed == [True] * 5 + [False]  # trained while beta < 1 at the update, frozen from beta = 1
    # The first rollout (25 of 50 steps: no time-out to bootstrap) trains on target + 1 x dense; at w = 0
    # the dense reward is gone (what remains is the target and the time-out bootstrap).
    assert float(metrics[0]["blended_reward"]) == pytest.approx(
        float(metrics[0]["target_reward"]) + float(metrics[0]["dense_reward"]), rel=1e-5)
    assert float(metrics[0]["dense_reward"]) > 0.0
    assert float(metrics[5]["blended_reward"]) < 0.5 * float(metrics[0]["blended_reward"])
    for m in metrics:
        for k in ("loss", "pg_loss", "v_loss", "dense_reward", "step_success"):
            assert np.isfinite(m[k]), k
    assert 0.0 <= float(metrics[0]["disc_acc_policy"]) <= 1.0 and 0.0 <= float(metrics[0]["disc_acc_demo"]) <= 1.0


def test_late_phase_learning_rate_reaches_the_optimizer_inside_jit(tiny_run):
    _, states, metrics = tiny_run
    lr = lambda s: float(s.opt_state[1].hyperparams["learning_rate"])
    # The iteration sets the rate of its own phase before its SGD passes (beta before the update).
    assert [lr(s) for s in states[1:]] == pytest.approx([3e-4, 3e-4, 3e-4, 7e-5, 7e-5, 7e-5], rel=1e-6)
    assert [float(m["ent_coef"]) for m in metrics] == pytest.approx([0.005] * 3 + [0.001] * 3, rel=1e-6)


def test_late_phase_entropy_coefficient_reaches_the_loss(tiny_run):
    trainer, states, _ = tiny_run
    early, late = states[1], states[4]  # beta 0.25 and 0.875
    rng = np.random.default_rng(0)
    n = 16
    mb = {"obs": jnp.asarray(rng.normal(size=(n, trainer.env.observation_size)), jnp.float32),
          "action": jnp.asarray(rng.normal(size=(n, 4)), jnp.float32), "log_prob": jnp.zeros((n,)),
          "advantage": jnp.asarray(rng.normal(size=(n,)), jnp.float32), "target": jnp.zeros((n,))}
    net = lambda prm, obs: trainer.apply((prm, early.obs_stats), obs)
    l_early, m_early = trainer.algorithm.loss(early.params, net, mb, early.schedule)
    l_late, m_late = trainer.algorithm.loss(early.params, net, mb, late.schedule)
    np.testing.assert_allclose(float(l_late - l_early), -(0.001 - 0.005) * float(m_early["entropy"]), rtol=1e-4)


def test_short_training_run_on_fetch_slide_has_finite_losses_and_a_learning_discriminator():
    cfg = config_from_dict({**TINY, "env": {**PICK, "name": "fetch-slide"},
                            "reward": {**TINY["reward"], "alpha": 0.1, "update_every": 4}})
    trainer = make_train(cfg)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    chunk = jax.jit(lambda s: jax.lax.scan(lambda c, _: trainer.iteration(c), s, None, length=8))
    state, m = chunk(state)
    m = jax.device_get(m)
    for k in ("loss", "pg_loss", "v_loss", "dense_reward", "disc_loss", "grad_norm"):
        assert np.all(np.isfinite(m[k])), k
    np.testing.assert_allclose(m["beta"], [0, 0, 0, 0.1, 0.1, 0.1, 0.1, 0.2], atol=1e-6)
    # The discriminator learns to tell the rollouts from the demos (means of three updates: the policy moves too).
    assert m["disc_loss"][-3:].mean() < m["disc_loss"][:3].mean()
    assert trainer.demonstrations.env_id == "fetch-slide" and trainer.demonstrations.size == 4 * 50


def test_reward_config_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"reward.variant='linear' is out of range: allowed one of constant, random"):
        config_from_dict({"reward": {"variant": "linear"}})
    with pytest.raises(ConfigError, match="method=reward needs an env with a rule demonstrator"):
        config_from_dict({"method": "reward", "env": {"name": "pyflags-reach"}})
    with pytest.raises(ConfigError, match="reward.disc_minibatches=3 must divide"):
        config_from_dict({"method": "reward", "env": PICK, "ppo": {"num_envs": 4, "unroll_length": 8},
                          "reward": {"disc_minibatches": 3}})
    # Plain PPO does not read the reward section's cross-checks.
    config_from_dict({"ppo": {"num_envs": 4, "unroll_length": 8}, "reward": {"disc_minibatches": 3}})
    with pytest.raises(ConfigError, match=r"reward.irl_reward='f' is out of range: allowed one of softplus, logit, "
                                          r"shaping"):
        config_from_dict({"reward": {"irl_reward": "f"}})
    with pytest.raises(ConfigError, match=r"reward.irl_reward='shaping' needs reward.discriminator='airl'"):
        config_from_dict({"method": "reward", "env": PICK,
                          "reward": {"discriminator": "gail", "irl_reward": "shaping"}})
    with pytest.raises(ConfigError, match="reward.demo_file='nowhere.npz': no such file"):
        config_from_dict({"method": "reward", "env": PICK, "reward": {"demo_file": "nowhere.npz"}})


def test_relabelled_reward_is_what_gae_and_the_value_loss_see(monkeypatch):
    """The hook's reward (not the env's) reaches GAE: a constant +10 per step moves the value targets to
    about 10 / (1 - gamma) and the value loss with them; without the hook, the same run is plain PPO."""
    import dataclasses

    import jaxphase.onpolicy.train as train_module

    cfg = config_from_dict({"env": PICK, "network": {"hidden": [16, 16], "shared": False},
                            "ppo": {"num_envs": 4, "unroll_length": 10, "num_minibatches": 1, "update_epochs": 1,
                                    "gamma": 0.9, "normalize_advantage": True}})
    original = train_module.make_algorithm

    def first_v_loss(bonus: float | None) -> float:
        def patched(*args, **kwargs):
            algo = original(*args, **kwargs)
            if bonus is None:
                return algo
            return dataclasses.replace(algo, relabel=lambda sch, tr, model, key: ({**tr, "reward": tr["reward"] + bonus}, {}))

        monkeypatch.setattr(train_module, "make_algorithm", patched)
        trainer = train_module.make_train(cfg)
        _, m = jax.jit(trainer.iteration)(jax.jit(trainer.init)(jax.random.PRNGKey(0)))
        return float(m["v_loss"])

    plain, shifted = first_v_loss(None), first_v_loss(10.0)
    assert plain < 1.0  # the paper's 0/1 reward, mostly 0, and an untrained critic
    assert shifted > 50.0 * max(plain, 1e-3)  # targets ~ 10 sum_k 0.9^k, far from the critic's ~0


def test_irl_reward_setting_reaches_the_relabelled_reward():
    """reward.irl_reward picks the dense reward inside the trainer's relabel hook: at w = 1 (beta = 0, V1),
    "shaping" adds f(s, s') = logit + log pi and "softplus" adds softplus(logit), on the same transitions."""
    trainers = {form: make_train(config_from_dict({**TINY, "reward": {**TINY["reward"], "irl_reward": form}}))
                for form in ("softplus", "shaping")}
    state = jax.jit(trainers["softplus"].init)(jax.random.PRNGKey(0))
    demos = trainers["softplus"].demonstrations.arrays()
    n = 20
    tr = {k: demos[k][:n] for k in DISC_FIELDS}
    tr = {**tr, "reward": np.zeros((n,), np.float32), "log_prob": np.linspace(-6.0, 2.0, n).astype(np.float32)}
    model = (state.params, state.obs_stats)
    out = {form: jax.jit(t.algorithm.relabel)(state.schedule, tr, model, jax.random.PRNGKey(1))[0]["reward"]
           for form, t in trainers.items()}
    disc = irl.Discriminator("airl", tuple(TINY["reward"]["disc_hidden"]), TINY["ppo"]["gamma"])
    stats = state.obs_stats
    batch = {**tr, "obs": stats.normalize(tr["obs"]), "next_obs": stats.normalize(tr["next_obs"])}
    logit = np.asarray(disc.apply(state.schedule.disc_params, batch, tr["log_prob"]))
    np.testing.assert_allclose(np.asarray(out["softplus"]), np.log1p(np.exp(logit)), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(out["shaping"]), logit + tr["log_prob"], rtol=1e-5, atol=1e-5)
