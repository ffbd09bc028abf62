"""Temporal phasing: the behaviour mixer, the IS loss, the phase schedule, and a short end-to-end run."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envs.pyflags.env import brax_training
from jaxphase.config import LOG_Z_SIGN, TemporalConfig, config_from_dict
from jaxphase.ppo.losses import ppo_loss
from jaxphase.ppo.rollout import make_rollout
from jaxphase.onpolicy.train import make_train
from jaxphase.temporal import schedule as phase
from jaxphase.temporal.losses import temporal_loss
from jaxphase.temporal.mixing import rl_control


# --- the mixer ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("beta", [0.0, 0.1, 0.5, 0.9, 1.0])
def test_step_mixing_gives_the_rl_policy_a_binomial_share_beta(beta):
    n = 200_000
    steps = jnp.zeros((n,), jnp.int32)
    rl = np.asarray(rl_control("step", jnp.float32(beta), steps, jnp.zeros((n,), bool), jax.random.PRNGKey(3), 4, 100))
    tol = 5.0 * np.sqrt(beta * (1 - beta) / n)  # 5 binomial standard errors
    assert abs(rl.mean() - beta) <= tol
    if beta in (0.0, 1.0):
        assert rl.mean() == beta


def _mix_episode(mixing: str, beta: float, horizon: int = 40, envs: int = 4000, m: int = 4) -> np.ndarray:
    """(horizon, envs) choices of a whole episode, carrying `previous` as the rollout does."""

    def body(prev, inp):
        t, key = inp
        rl = rl_control(mixing, jnp.float32(beta), jnp.full((envs,), t), prev, key, m, horizon)
        return rl, rl

    _, rl = jax.lax.scan(body, jnp.zeros((envs,), bool),
                         (jnp.arange(horizon), jax.random.split(jax.random.PRNGKey(7), horizon)))
    return np.asarray(rl)


def test_block_mixing_holds_each_draw_for_m_steps():
    rl = _mix_episode("block", 0.3, m=4)
    blocks = rl.reshape(10, 4, -1)
    assert (blocks == blocks[:, :1]).all()  # constant within every block of 4 steps
    changes = (rl[1:] != rl[:-1]).any(axis=1)
    assert not changes[np.arange(39) % 4 != 3].any()  # it only changes at block starts
    first = blocks[:, 0].ravel()
    assert abs(first.mean() - 0.3) <= 5 * np.sqrt(0.3 * 0.7 / first.size)


@pytest.mark.parametrize("beta,handover", [(0.0, 0), (0.25, 10), (0.5, 20), (1.0, 40)])
def test_prefix_mixing_hands_over_at_beta_times_horizon(beta, handover):
    rl = _mix_episode("prefix", beta, horizon=40, envs=3)
    assert rl[:handover].all() and not rl[handover:].any()


# --- rollouts at beta = 0 and beta = 1 ---------------------------------------------------------------
TINY = {
    "env": {"name": "pyflags", "horizon": 1000, "opponent_noise": 0.2},
    "network": {"hidden": [16, 16]},
    "ppo": {"num_envs": 4, "unroll_length": 48, "num_minibatches": 2, "update_epochs": 1, "total_steps": 192},
}


def _trainer(method: str, **temporal):
    raw = {**TINY, "method": method, "temporal": temporal}
    return make_train(config_from_dict(raw))


def _rollout(trainer, state, key):
    cfg = trainer.config
    env = brax_training.EpisodeWrapper(trainer.env, episode_length=cfg.env.horizon, action_repeat=1)
    zero_value = lambda model, obs: jnp.zeros(obs.shape[:-1])
    run = make_rollout(env, trainer.algorithm.behaviour, zero_value, cfg.ppo.num_envs, cfg.ppo.unroll_length,
                       cfg.ppo.gamma)
    out = jax.jit(run)((state.params, state.obs_stats), state.env_state, state.episodes, state.schedule, key)
    return out[3]


def test_beta_zero_reproduces_the_rule_player_exactly():
    # demo_noise 1e-9: the noisy player never replaces a dimension in this rollout, i.e. it is the rule player.
    trainer = _trainer("temporal", demo_noise=1e-9)
    state = trainer.init(jax.random.PRNGKey(0))
    tr = _rollout(trainer, state, jax.random.PRNGKey(1))
    env = trainer.env

    def rule_step(s, _):
        nxt = jax.vmap(env.step)(s, jax.vmap(env.rule_action)(s))
        return nxt, s.obs

    _, obs = jax.lax.scan(rule_step, state.env_state, None, length=trainer.config.ppo.unroll_length)
    np.testing.assert_array_equal(np.asarray(tr["obs"]), np.asarray(obs))
    assert np.all(np.asarray(tr["demo"]) == 1.0)
    # log q = 3 log(1 - eps) (every dim kept) + log(half widths) = log(1 * 0.5): the stored-space density.
    np.testing.assert_allclose(np.asarray(tr["log_prob"]), 3 * np.log1p(-1e-9) + np.log(0.5), rtol=1e-6)


def test_beta_one_reproduces_the_policy_exactly():
    tp = _trainer("temporal", beta_init=1.0)
    ppo = _trainer("ppo")
    state = tp.init(jax.random.PRNGKey(0))
    ppo_state = ppo.init(jax.random.PRNGKey(0))
    a = _rollout(tp, state, jax.random.PRNGKey(2))
    b = _rollout(ppo, ppo_state, jax.random.PRNGKey(2))
    # Two different compiled programs: XLA may fuse their arithmetic differently (it does once the XLA flag
    # that envs.fetch sets for MJX is in the process), which moves the last bit of some floats (seen:
    # 6e-8 on 0.8% of the observations). The same trajectory is what is asserted, to float32 rounding.
    for k in ("obs", "action", "log_prob", "reward"):
        np.testing.assert_allclose(np.asarray(a[k]), np.asarray(b[k]), rtol=1e-6, atol=1e-6, err_msg=k)
    np.testing.assert_array_equal(np.asarray(a["done"]), np.asarray(b["done"]))
    assert np.all(np.asarray(a["demo"]) == 0.0)


@pytest.mark.parametrize("jitter", [0.0, 0.1])
def test_demonstrator_steps_store_the_behaviour_probability_of_the_noisy_player(jitter):
    from envs.pyflags.rules import behaviour_log_prob

    trainer = _trainer("temporal", demo_noise=0.3, demo_jitter=jitter)
    state = trainer.init(jax.random.PRNGKey(4))
    model = (state.params, state.obs_stats)
    for k in range(3):  # three steps' worth of fresh draws on the initial states
        stored, env_action, log_prob, extras, _ = trainer.algorithm.behaviour(
            model, state.env_state, state.schedule, jax.random.PRNGKey(10 + k))
        rule = jax.vmap(trainer.env.rule_action)(state.env_state)
        expect = behaviour_log_prob(rule, env_action, 0.3, jitter) + np.log(0.5)  # + log(half widths 1 and 0.5)
        assert np.all(np.asarray(extras["demo"]) == 1.0)  # beta = 0: only the demonstrator acts
        np.testing.assert_allclose(np.asarray(log_prob), np.asarray(expect), rtol=1e-6)
        np.testing.assert_allclose(np.asarray(trainer_to_env(stored)), np.asarray(env_action), atol=1e-6)


def trainer_to_env(stored):
    from jaxphase import distributions

    return distributions.to_env(stored, distributions.PYFLAGS_ACTIONS)


@pytest.mark.parametrize("mixing,beta", [("prefix", 0.5), ("block", 0.5)])
def test_v2_and_v3_restart_with_every_episode_in_a_real_rollout(mixing, beta):
    # horizon 20, 48 steps: episodes restart at steps 20 and 40 of the rollout (time-outs reset inside it).
    raw = {**TINY, "method": "temporal", "env": {**TINY["env"], "horizon": 20},
           "temporal": {"mixing": mixing, "beta_init": beta, "block_steps": 4}}
    trainer = make_train(config_from_dict(raw))
    state = trainer.init(jax.random.PRNGKey(0))
    tr = jax.device_get(_rollout(trainer, state, jax.random.PRNGKey(3)))
    rl = 1.0 - tr["demo"]  # (48, 4)
    step_in_episode = np.arange(48) % 20
    assert np.all(tr["done"][step_in_episode == 19] == 1.0) and np.all(tr["done"][step_in_episode != 19] == 0.0)
    if mixing == "prefix":
        expect = (step_in_episode < 10).astype(float)[:, None] * np.ones((1, 4))
        np.testing.assert_array_equal(rl, expect)
    else:
        block = (np.arange(48) // 20) * 5 + step_in_episode // 4  # episode, then block within it
        for b in np.unique(block):
            rows = rl[block == b]
            assert (rows == rows[0]).all()  # one draw per block of 4 steps, blocks restart with the episode
        assert 0.2 < rl.mean() < 0.8


# --- the loss ----------------------------------------------------------------------------------------
def _batch(rng, n, demo_fraction):
    means = rng.normal(size=(n, 2)) * 0.5
    log_std = np.full((n, 2), -0.5) + rng.normal(size=(n, 2)) * 0.1
    logits = rng.normal(size=(n, 1))
    value = rng.normal(size=n)
    params = {"means": means, "log_std": log_std, "logits": logits, "value": value}
    action = np.concatenate([rng.normal(size=(n, 2)), (rng.random((n, 1)) < 0.5)], -1)
    batch = {"obs": np.zeros((n, 1)), "action": action, "log_prob": rng.normal(size=n) * 0.7 - 2.5,
             "advantage": rng.normal(size=n), "target": rng.normal(size=n),
             "demo": (rng.random(n) < demo_fraction).astype(np.float64)}
    return params, batch


def _apply(params, obs):
    return params["means"], params["log_std"], params["logits"], params["value"]


def _numpy_loss(params, batch, clip, vf, ent_coef, w_r, log_z_sign=-1.0):
    m, ls, lg, v = params["means"], params["log_std"], params["logits"], params["value"]
    u, b = batch["action"][:, :2], batch["action"][:, 2:]
    std = np.exp(ls)
    logp = np.sum(-0.5 * ((u - m) / std) ** 2 - ls - 0.5 * np.log(2 * np.pi), -1)
    p = 1 / (1 + np.exp(-lg))
    logp += np.sum(np.where(b > 0.5, np.log(p), np.log(1 - p)), -1)
    adv = batch["advantage"]
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    rho = np.exp(logp - batch["log_prob"])
    c = np.clip(rho, 1 - clip, 1 + clip)
    d = batch["demo"]
    term = np.maximum(-adv * rho, -adv * c)
    l_rl = np.sum((1 - d) * term) / np.sum(1 - d)
    z = np.sum(d * np.maximum(rho, c))
    l_is = np.sum(d * term) / z + log_z_sign * w_r * np.log(z)
    l_v = 0.5 * np.mean((v - batch["target"]) ** 2)
    h = np.mean(np.sum(ls + 0.5 * np.log(2 * np.pi * np.e), -1) + np.sum(-p * np.log(p) - (1 - p) * np.log(1 - p), -1))
    return l_rl + l_is + vf * l_v - ent_coef * h, l_rl, l_is


@pytest.mark.parametrize("log_z_sign", [-1.0, 1.0], ids=["maximise-log-z", "minimise-log-z"])
def test_is_loss_equals_the_formula_computed_in_numpy(log_z_sign):
    params, batch = _batch(np.random.default_rng(0), 64, 0.6)
    with jax.enable_x64(True):
        jp, jb = jax.tree.map(jnp.asarray, (params, batch))
        loss, metrics = temporal_loss(jp, _apply, jb, 0.3, 0.5, 0.005, jnp.float64(1e-2), True, True, log_z_sign)
    expect, l_rl, l_is = _numpy_loss(params, batch, 0.3, 0.5, 0.005, 1e-2, log_z_sign)
    np.testing.assert_allclose(float(loss), expect, rtol=1e-10)
    np.testing.assert_allclose(float(metrics["pg_loss"]), l_rl, rtol=1e-10)
    np.testing.assert_allclose(float(metrics["is_loss"]), l_is, rtol=1e-10)


@pytest.mark.parametrize("log_z, direction", [("maximise", 1.0), ("minimise", -1.0)])
def test_the_regulariser_pulls_the_policy_toward_the_demonstrator_actions_when_maximised(log_z, direction):
    """With zero advantages only w_r log Z moves the policy: gradient descent on the default loss raises
    the policy's log-probability of the demonstrator's actions (guided policy search's regulariser); the
    spec's literal sign lowers it."""
    params, batch = _batch(np.random.default_rng(3), 64, 0.5)
    batch["advantage"][:] = 0.0
    sign = LOG_Z_SIGN[TemporalConfig(log_z=log_z).log_z]  # what temporal_algorithm passes to the loss
    jp, jb = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), (params, batch))
    loss = lambda p: temporal_loss(p, _apply, jb, 0.3, 0.5, 0.0, jnp.float32(1e-2), True, True, sign)
    stepped = jax.tree.map(lambda p, g: p - 1.0 * g, jp, jax.grad(lambda p: loss(p)[0])(jp))
    before, after = loss(jp)[1]["demo_log_rho"], loss(stepped)[1]["demo_log_rho"]
    assert direction * float(after - before) > 1e-4, (float(before), float(after))


def test_without_demonstrator_steps_it_is_the_ppo_loss():
    params, batch = _batch(np.random.default_rng(1), 64, 0.0)
    jp, jb = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), (params, batch))
    tp, tp_m = temporal_loss(jp, _apply, jb, 0.2, 0.5, 0.005, jnp.float32(1e-3), True, True)
    ref, ref_m = ppo_loss(jp, _apply, jb, 0.2, 0.5, 0.005, True)
    np.testing.assert_allclose(float(tp), float(ref), rtol=1e-6)
    assert float(tp_m["is_loss"]) == 0.0
    g_tp = jax.grad(lambda p: temporal_loss(p, _apply, jb, 0.2, 0.5, 0.005, jnp.float32(1e-3), True, True)[0])(jp)
    g_ref = jax.grad(lambda p: ppo_loss(p, _apply, jb, 0.2, 0.5, 0.005, True)[0])(jp)
    for a, b in zip(jax.tree.leaves(g_tp), jax.tree.leaves(g_ref)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-8)


def test_gradients_are_finite_and_no_is_drops_the_demonstrator_policy_term():
    params, batch = _batch(np.random.default_rng(2), 64, 0.5)
    batch["log_prob"][:8] = -60.0  # ratios up to e^55: extreme but finite in float32
    batch["log_prob"][8:16] = 30.0
    jp, jb = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), (params, batch))
    for use_is in (True, False):
        grads = jax.grad(lambda p: temporal_loss(p, _apply, jb, 0.3, 0.5, 0.005, jnp.float32(1e-2), use_is, True)[0])(jp)
        assert all(np.isfinite(np.asarray(g)).all() for g in jax.tree.leaves(grads))
    # No IS: the policy gradient on a demonstrator step's means is zero; its value still gets a gradient.
    grads = jax.grad(lambda p: temporal_loss(p, _apply, jb, 0.3, 0.5, 0.0, jnp.float32(1e-2), False, True)[0])(jp)
    demo = np.asarray(batch["demo"]) > 0.5
    assert np.all(np.asarray(grads["means"])[demo] == 0.0)
    assert np.all(np.asarray(grads["value"])[demo] != 0.0)
    assert np.any(np.asarray(grads["means"])[~demo] != 0.0)


# --- the schedule ------------------------------------------------------------------------------------
def _run_schedule(cfg: TemporalConfig, scores, returns=None):
    """Episodes of one env, one after the other, all fresh."""
    returns = np.zeros_like(scores) if returns is None else returns
    s = phase.init_phase(cfg, 1)
    betas = []
    step = jax.jit(lambda s, sc, r: phase.on_episode(s, jnp.int32(0), sc, r, jnp.bool_(True), cfg))
    for sc, r in zip(scores, returns):
        s = step(s, jnp.float32(sc), jnp.float32(r))
        betas.append(float(phase.beta(s, cfg)))
    return s, np.array(betas)


def test_dynamic_step_advances_only_when_the_window_passes_the_threshold():
    cfg = TemporalConfig(window=5, alpha=0.25, threshold=0.0)
    windows = [[0, 0, 0, 1, -1], [-1, 0, 0, 0, 0], [1, -1, -1, 0, 0], [0, 1, 0, 0, 0], [1, 1, 1, 1, 1],
               [1, 1, 0, 0, 0], [0, 0, 0, 0, 0], [-1, 1, -1, 1, 0]]
    # window means: 0 (pass), -0.2 (stay), -0.2 (stay), 0.2, 1, 0.4 (pass: beta 1), 0, 0 (stay at 1)
    _, betas = _run_schedule(cfg, np.array(windows, np.float32).ravel())
    ends = betas[4::5]
    np.testing.assert_allclose(ends, [0.25, 0.25, 0.25, 0.5, 0.75, 1.0, 1.0, 1.0])
    assert (np.diff(betas)[np.arange(39) % 5 != 3] == 0).all()  # beta only moves at window ends (episodes 5, 10, ..)
    assert betas.max() == 1.0


def test_beta_reaches_exactly_one_with_steps_that_do_not_add_up_in_float():
    cfg = TemporalConfig(window=1, alpha=0.1, threshold=0.0)
    s, betas = _run_schedule(cfg, np.zeros(30, np.float32))
    assert betas[9] == 1.0 and betas[8] < 1.0 and int(s.advances) == 10
    cfg = TemporalConfig(window=1, alpha=0.015, beta_init=0.1)  # the Fetch step: 60 advances
    _, betas = _run_schedule(cfg, np.zeros(80, np.float32))
    assert betas[59] == 1.0 and betas[58] < 1.0


def test_fixed_step_advances_on_its_clock_whatever_the_score():
    cfg = TemporalConfig(schedule="fixed", fixed_interval=7, alpha=0.1, window=5)
    scores = np.full(100, -1.0, np.float32)  # every window fails the threshold
    _, betas = _run_schedule(cfg, scores)
    expect = np.minimum(0.1 * (np.arange(1, 101) // 7), 1.0)
    np.testing.assert_allclose(betas, expect, atol=1e-6)


def test_w_r_falls_tenfold_on_improvement_rises_otherwise_within_bounds():
    cfg = TemporalConfig(w_r_init=1e-3, w_r_min=1e-6, w_r_max=1e-2)
    returns = np.array([0, 1, 2, 3, 4, 5, 5, 4, 3, 2, 1], np.float32)
    s, _ = _run_schedule(cfg, np.zeros_like(returns), returns)
    seen = []
    s = phase.init_phase(cfg, 1)
    for r in returns:
        s = phase.on_episode(s, jnp.int32(0), jnp.float32(0), jnp.float32(r), jnp.bool_(True), cfg)
        seen.append(float(s.w_r))
    # first episode: no previous return, unchanged; then /10 on each rise (clipped at 1e-6), x10 on ties and falls
    expect = [1e-3, 1e-4, 1e-5, 1e-6, 1e-6, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-2]
    np.testing.assert_allclose(seen, expect, rtol=1e-5)


def _numpy_update_phase(cfg: TemporalConfig, state: dict, done, score, ret) -> dict:
    """The rule written out: episodes in time-then-env order; an episode counts toward the window only if
    it began at the current advances; w_r follows each env's own previous return."""
    s = {k: np.array(v, dtype=np.float64 if k in ("w_r", "last_return", "windows_total") else None)
         for k, v in state.items()}
    rollout_advances = int(s["advances"])
    T, N = done.shape
    for t in range(T):
        for e in range(N):
            if done[t, e] < 0.5:
                continue
            if s["started_at"][e] == s["advances"]:
                s["window_sum"] = s["window_sum"] + score[t, e]
                s["window_count"] = s["window_count"] + 1
                if s["window_count"] >= cfg.window:
                    mean = s["window_sum"] / s["window_count"]
                    if mean >= cfg.threshold and cfg.alpha * s["advances"] < 1 - 1e-6:
                        s["advances"] = s["advances"] + 1
                    s["window_sum"], s["window_count"], s["window_score"] = 0.0, 0, mean
                    s["windows"], s["windows_total"] = s["windows"] + 1, s["windows_total"] + mean
            prev = s["last_return"][e]
            if not np.isnan(prev):
                w = s["w_r"] / 10 if ret[t, e] > prev else s["w_r"] * 10
                s["w_r"] = min(max(w, cfg.w_r_min), cfg.w_r_max)
            s["last_return"][e] = ret[t, e]
            s["episodes"] = s["episodes"] + 1
            s["started_at"][e] = rollout_advances
    return s


def test_update_phase_matches_the_rule_written_out_over_several_rollouts():
    cfg = TemporalConfig(window=3, alpha=0.1)
    rng = np.random.default_rng(0)
    state = phase.init_phase(cfg, 6)
    ref = {f.name: np.asarray(getattr(state, f.name)) for f in dataclasses.fields(state)}
    update = jax.jit(lambda s, d, sc, r: phase.update_phase(s, d, sc, r, cfg))
    for _ in range(5):
        done = (rng.random((20, 6)) < 0.15).astype(np.float32)
        score = rng.integers(-1, 2, size=(20, 6)).astype(np.float32) + 0.5 * (rng.random((20, 6)) < 0.3)
        ret = rng.normal(size=(20, 6)).astype(np.float32)
        state = update(state, jnp.asarray(done), jnp.asarray(score), jnp.asarray(ret))
        ref = _numpy_update_phase(cfg, ref, done, score, ret)
        for k, v in ref.items():
            np.testing.assert_allclose(np.asarray(getattr(state, k)), v, rtol=1e-5, atol=1e-6, err_msg=k)
    assert int(state.advances) > 0


def test_episodes_begun_before_an_advance_stay_out_of_the_next_window():
    # 4 envs whose episodes all end together (as PyFlags' do): window 2 closes after 2 of the 4 and advances;
    # the other 2 were played at the old beta, and so were the 4 already running: none of them may count.
    cfg = TemporalConfig(window=2, alpha=0.25)
    s = phase.init_phase(cfg, 4)
    ends_now = jnp.zeros((3, 4)).at[2].set(1.0)
    zeros = jnp.zeros((3, 4))
    s = phase.update_phase(s, ends_now, zeros, zeros, cfg)  # rollout 1: 4 episodes end at its last step
    assert int(s.advances) == 1 and int(s.window_count) == 0
    s = phase.update_phase(s, ends_now, zeros, zeros, cfg)  # rollout 2: episodes begun in rollout 1, stale
    assert int(s.advances) == 1 and int(s.window_count) == 0 and int(s.episodes) == 8
    s = phase.update_phase(s, ends_now, zeros, zeros, cfg)  # rollout 3: begun in rollout 2 at beta 0.25
    assert int(s.advances) == 2


# --- end to end --------------------------------------------------------------------------------------
def test_a_short_temporal_phasing_run_advances_beta_with_finite_losses():
    raw = {**TINY, "method": "temporal", "env": {**TINY["env"], "horizon": 64},
           "ppo": {**TINY["ppo"], "total_steps": 192 * 6},
           "temporal": {"window": 4, "alpha": 0.25}, "run": {"seeds": 2, "chunk_iterations": 6}}
    trainer = make_train(config_from_dict(raw))
    state = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), 2))
    state, metrics = jax.jit(jax.vmap(trainer.chunk))(state)
    metrics = jax.device_get(metrics)
    assert np.isfinite(metrics["loss"]).all() and np.isfinite(metrics["is_loss"]).all()
    assert (metrics["beta"][:, -1] > 0.0).all()  # every seed advanced at least once (each has its own beta)
    assert (np.diff(metrics["beta"], axis=1) >= 0).all()
    assert np.all(metrics["phase_episodes"][:, -1] == 4 * (6 * 48 // 64))  # 4 envs, each 4 whole episodes


# --- the demonstrator's behaviour density -----------------------------------------------------------
def test_jittered_demonstrator_log_prob_is_a_normalised_density_matching_its_samples():
    from envs.pyflags.rules import behaviour_log_prob, noisy_action

    eps, jitter = 0.2, 0.1
    rule = jnp.array([0.95, 0.3, 0.0])
    grid_a = jnp.linspace(-1.6, 1.6, 1601)
    grid_l = jnp.linspace(-0.6, 1.6, 1101)
    aa, ll = jnp.meshgrid(grid_a, grid_l, indexing="ij")
    total = 0.0
    for fire in (0.0, 1.0):
        acts = jnp.stack([aa, ll, jnp.full_like(aa, fire)], -1)
        dens = jnp.exp(behaviour_log_prob(jnp.broadcast_to(rule, acts.shape), acts, eps, jitter))
        total += float(dens.sum() * (grid_a[1] - grid_a[0]) * (grid_l[1] - grid_l[0]))
    assert abs(total - 1.0) < 5e-3
    # Samples: the fraction kept near the rule value matches (1 - eps) x P(|N| < 2 sigma).
    keys = jax.random.split(jax.random.PRNGKey(0), 3)
    n = 100_000
    acts, _ = noisy_action(jnp.broadcast_to(rule, (n, 3)), jax.random.uniform(keys[0], (n, 3)),
                           jax.random.uniform(keys[1], (n, 3)), eps, jitter, jax.random.normal(keys[2], (n, 3)))
    near = np.abs(np.asarray(acts[:, 1]) - 0.3) < 2 * jitter
    expect = (1 - eps) * 0.9545 + eps * (4 * jitter / 1.0)
    assert abs(near.mean() - expect) < 0.01


# --- the authors' code as options (../shared/spec/authors-code.md) -----------------------------------
def test_doubling_schedule_with_free_first_window_and_running_mean_bar_by_hand():
    """beta_k = 0.1 (2^k - 1): 0 -> 0.1 -> 0.3 -> 0.7 -> 1. The first window passes though it scores -1; a
    later one must reach max(0, the mean of all earlier windows, passed or failed)."""
    cfg = TemporalConfig(window=1, alpha=0.1, beta_update="double", free_first_window=True,
                         pass_bar="running_mean")
    scores = [-1.0, 0.0, -0.5, 0.2, 0.1, 0.3, 5.0]
    # running mean of the earlier windows before each: -, -1, -0.5, -0.5, -0.325, -0.24, -0.15
    # bar = max(0, that): 0 (free), 0, 0, 0, 0, 0, 0 -> passes: free, 0, no, 0.2, 0.1, 0.3 (beta 1), 5 (at 1)
    _, betas = _run_schedule(cfg, np.array(scores, np.float32))
    np.testing.assert_allclose(betas, [0.1, 0.3, 0.3, 0.7, 1.0, 1.0, 1.0], atol=1e-6)
    # The bar is the running mean once that is above the threshold: window means 2, 1 (fails: bar 2), 1.6 (bar 1.5)
    cfg = TemporalConfig(window=1, alpha=0.1, beta_update="double", pass_bar="running_mean")
    s, betas = _run_schedule(cfg, np.array([2.0, 1.0, 1.6], np.float32))
    np.testing.assert_allclose(betas, [0.1, 0.1, 0.3], atol=1e-6)
    assert int(s.windows) == 3 and float(s.windows_total) == pytest.approx(4.6)
    # Without the free first window a failing first window holds beta at 0, as the appendix does.
    _, betas = _run_schedule(TemporalConfig(window=1, beta_update="double"), np.array([-1.0, 0.0], np.float32))
    np.testing.assert_allclose(betas, [0.0, 0.1], atol=1e-6)


def test_w_r_held_fixed_when_adaptation_is_off():
    returns = np.array([0, 1, 2, 3], np.float32)  # adapting, w_r would fall to 1e-6
    s, _ = _run_schedule(TemporalConfig(w_r_init=1e-3, w_r_adapt=False), np.zeros_like(returns), returns)
    assert float(s.w_r) == pytest.approx(1e-3)
    s, _ = _run_schedule(TemporalConfig(w_r_init=1e-3), np.zeros_like(returns), returns)
    assert float(s.w_r) == pytest.approx(1e-6)


def test_per_step_noise_replaces_the_whole_action_and_constant_q_is_the_authors():
    from envs.pyflags.rules import behaviour_log_prob_per_step, constant_log_q, noisy_action

    n, eps = 20_000, 0.2
    rule = jnp.broadcast_to(jnp.array([0.4, 1.0, 0.0]), (n, 3))
    keys = jax.random.split(jax.random.PRNGKey(5), 2)
    act, logq = noisy_action(rule, jax.random.uniform(keys[0], (n, 3)), jax.random.uniform(keys[1], (n, 3)), eps,
                             per_step=True)
    act, logq = np.asarray(act), np.asarray(logq)
    kept = np.all(act[:, :2] == np.asarray(rule)[:, :2], axis=1)
    changed = act[:, :2] != np.asarray(rule)[:, :2]
    assert np.all(changed[~kept])  # replaced: both continuous dims at once, never one alone
    assert abs((~kept).mean() - eps) < 5 * np.sqrt(eps * (1 - eps) / n)
    assert np.all(act[kept, 2] == 0.0)  # the kept fire is the rule's
    # The density form: log(1 - eps) at the rule action, log(eps x 1/2 x 1/2 x 1/2) for a uniform one
    np.testing.assert_allclose(logq[kept], np.log(0.8), rtol=1e-6)
    np.testing.assert_allclose(logq[~kept], np.log(0.2 * 0.5 * 0.5), rtol=1e-6)
    np.testing.assert_allclose(np.asarray(behaviour_log_prob_per_step(rule, jnp.asarray(act), eps)), logq)
    # The authors' constants: q = 0.8^3 = 0.512 (neglogp 0.669) and (0.2 x 0.5)^3 = 0.001 (neglogp 6.908)
    cq = np.asarray(constant_log_q(rule, jnp.asarray(act), eps))
    np.testing.assert_allclose(-cq[kept], 0.669, atol=1e-3)
    np.testing.assert_allclose(-cq[~kept], 6.908, atol=1e-3)


def test_constant_q_reaches_the_stored_behaviour_log_prob_of_a_rollout():
    trainer = _trainer("temporal", demo_noise=0.2, demo_jitter=0.0, demo_noise_mode="per_step", demo_q="constant")
    state = trainer.init(jax.random.PRNGKey(4))
    tr = jax.device_get(_rollout(trainer, state, jax.random.PRNGKey(9)))
    assert np.all(tr["demo"] == 1.0)
    values = np.unique(np.round(tr["log_prob"], 4))
    np.testing.assert_allclose(values, [3 * np.log(0.1), 3 * np.log(0.8)], atol=1e-4)
    # the stored rule action is the clean one: where the demonstrator kept it, it equals the taken action
    kept = np.isclose(tr["log_prob"], 3 * np.log(0.8), atol=1e-4)
    np.testing.assert_array_equal(tr["action"][kept], tr["rule"][kept])


def test_authors_z_puts_the_mask_inside_the_clip_by_hand():
    params, batch = _batch(np.random.default_rng(7), 64, 0.5)
    with jax.enable_x64(True):
        jp, jb = jax.tree.map(jnp.asarray, (params, batch))
        _, m = temporal_loss(jp, _apply, jb, 0.3, 0.5, 0.005, jnp.float64(1e-3), True, True, 1.0, z_form="authors")
    mm, ls, lg = params["means"], params["log_std"], params["logits"]
    u, b = batch["action"][:, :2], batch["action"][:, 2:]
    logp = np.sum(-0.5 * ((u - mm) / np.exp(ls)) ** 2 - ls - 0.5 * np.log(2 * np.pi), -1)
    p = 1 / (1 + np.exp(-lg))
    logp += np.sum(np.where(b > 0.5, np.log(p), np.log(1 - p)), -1)
    adv = (batch["advantage"] - batch["advantage"].mean()) / (batch["advantage"].std() + 1e-8)
    r, d = np.exp(logp - batch["log_prob"]), batch["demo"]
    term = np.maximum(-adv * r, -adv * np.clip(r, 0.7, 1.3))
    z = np.sum(np.maximum(d * r, np.clip(d * r, 0.7, 1.3)))
    assert z >= 0.7 * np.sum(1 - d)  # every RL step adds 0.7
    np.testing.assert_allclose(float(m["is_loss"]), np.sum(d * term) / z + 1e-3 * np.log(z), rtol=1e-10)
    np.testing.assert_allclose(float(m["pg_loss"]), np.sum((1 - d) * term) / len(d), rtol=1e-10)


def test_reward_scale_multiplies_the_env_reward_and_not_the_bootstrap():
    trainer = _trainer("temporal", reward_scale=100.0)
    tr = {"reward": jnp.array([1.0, 0.5, -1.0]), "env_reward": jnp.array([1.0, 0.0, -1.0])}
    out, _ = trainer.algorithm.relabel(None, tr, None, None)
    np.testing.assert_allclose(np.asarray(out["reward"]), [100.0, 0.5, -100.0])
    assert _trainer("temporal").algorithm.relabel is None


# --- imitation objectives on demonstrator steps -----------------------------------------------------
def _imitation_batch(rng, n=64):
    params, batch = _batch(rng, n, 0.5)
    batch["bc_action"] = np.concatenate([rng.normal(size=(n, 2)) * 0.3, (rng.random((n, 1)) < 0.2)], -1)
    return params, batch


def _numpy_logp(params, action):
    m, ls, lg = params["means"], params["log_std"], params["logits"]
    logp = np.sum(-0.5 * ((action[:, :2] - m) / np.exp(ls)) ** 2 - ls - 0.5 * np.log(2 * np.pi), -1)
    p = 1 / (1 + np.exp(-lg))
    return logp + np.sum(np.where(action[:, 2:] > 0.5, np.log(p), np.log(1 - p)), -1)


@pytest.mark.parametrize("steps", ["demo", "all"])
@pytest.mark.parametrize("kind", ["sil", "awr", "dapg", "bc"])
def test_imitation_objectives_equal_numpy_on_a_hand_built_batch(kind, steps):
    params, batch = _imitation_batch(np.random.default_rng(11))
    beta = 0.3
    with jax.enable_x64(True):
        jp, jb = jax.tree.map(jnp.asarray, (params, batch))
        _, m = temporal_loss(jp, _apply, jb, 0.3, 0.5, 0.005, jnp.float64(1e-3), True, True, demo_loss=kind,
                             imitation_coef=0.7, beta=beta, awr_temperature=0.5, awr_max_weight=3.0,
                             imitation_steps=steps)
    logp = _numpy_logp(params, batch["bc_action"])
    adv = (batch["advantage"] - batch["advantage"].mean()) / (batch["advantage"].std() + 1e-8)
    d = batch["demo"] if steps == "demo" else np.ones_like(batch["demo"])
    weight = {"sil": (adv > 0).astype(float), "awr": np.minimum(np.exp(adv / 0.5), 3.0),
              "dapg": np.full_like(adv, 1.0 - beta), "bc": np.ones_like(adv)}[kind]
    expect = -0.7 * np.sum(d * weight * logp) / d.sum()
    np.testing.assert_allclose(float(m["imitation_loss"]), expect, rtol=1e-10)


@pytest.mark.parametrize("kind", ["is", "sil", "awr", "dapg", "bc"])
def test_demonstrator_step_gradient_does_not_vanish_when_the_policy_has_drifted(kind):
    """At log rho = -20 on every demonstrator step the IS term's gradient on the policy means is nil (it is
    proportional to rho); every imitation objective's is not. All advantages positive, so SIL keeps them."""
    params, batch = _imitation_batch(np.random.default_rng(12))
    batch["demo"][:] = 1.0
    batch["advantage"] = np.abs(batch["advantage"]) + 0.1
    batch["log_prob"] = _numpy_logp(params, batch["action"]) + 20.0  # rho = e^-20
    jp, jb = jax.tree.map(lambda x: jnp.asarray(x, jnp.float32), (params, batch))
    loss = lambda p: temporal_loss(p, _apply, jb, 0.3, 0.5, 0.0, jnp.float32(1e-3), True, False, demo_loss=kind,
                                   imitation_coef=0.1, beta=0.5)[0]
    g = np.abs(np.asarray(jax.grad(loss)(jp)["means"])).max()
    if kind == "is":
        assert g < 1e-8
    else:
        assert g > 1e-4, g


def test_imitation_moves_the_policy_toward_the_rule_player_in_a_short_run():
    """End to end at beta = 0: with advantage-filtered BC on the rule action the policy's mean action gets
    closer to the rule player's over 40 iterations; the appendix's IS term alone does not (measured: 0.40 ->
    0.17 against 0.41 -> 0.46, env units)."""
    def run(**temporal):
        raw = {**TINY, "method": "temporal", "env": {**TINY["env"], "horizon": 64},
               "ppo": {**TINY["ppo"], "total_steps": 192 * 40, "learning_rate": 1e-3, "update_epochs": 2},
               "temporal": {"alpha": 0.1, "window": 10_000, **temporal}, "run": {"chunk_iterations": 40}}
        trainer = make_train(config_from_dict(raw))
        _, metrics = jax.jit(trainer.chunk)(trainer.init(jax.random.PRNGKey(0)))
        d = np.asarray(metrics["rule_distance"])
        return d[:5].mean(), d[-5:].mean()

    first, last = run(demo_loss="sil", imitation_coef=1.0, bc_target="rule")
    assert last < 0.8 * first, (first, last)
    _, is_last = run()  # the same seed, start and budget
    assert last < 0.8 * is_last, (last, is_last)


def test_eval_sample_plays_sampled_actions_and_the_default_the_mode(tmp_path):
    """`jaxphase eval --sample` draws the actions as training does; without it the policy's mode plays, and
    the same seed gives the same result (the reset states do not depend on the flag)."""
    from jaxphase.evaluate import evaluate_policy

    raw = {**TINY, "method": "temporal", "env": {**TINY["env"], "horizon": 32}}
    trainer = make_train(config_from_dict(raw))
    state = trainer.init(jax.random.PRNGKey(0))
    model = (state.params, state.obs_stats)
    mode_a = evaluate_policy(trainer, model, episodes=4, seed=3)
    mode_b = evaluate_policy(trainer, model, episodes=4, seed=3)
    sampled = evaluate_policy(trainer, model, episodes=4, seed=3, sample=True)
    assert (mode_a.mean_return, mode_a.mean_score) == (mode_b.mean_return, mode_b.mean_score)
    assert sampled.sampled and not mode_a.sampled and "sampled actions" in str(sampled)


def test_rule_intent_label_is_the_rule_action_with_fire_held_through_the_reload():
    """bc_target rule_intent stores the rule's steering unchanged and fire 1 on every step where the rule
    fires or would fire with a loaded gun: never below the played rule's fire, above it while reloading."""
    raw = {**TINY, "method": "temporal", "ppo": {**TINY["ppo"], "unroll_length": 600, "total_steps": 2400},
           "temporal": {"demo_loss": "bc", "bc_target": "rule_intent", "imitation_steps": "all"}}
    trainer = make_train(config_from_dict(raw))
    assert "bc_action" in trainer.algorithm.data_keys
    tr = jax.device_get(_rollout(trainer, trainer.init(jax.random.PRNGKey(2)), jax.random.PRNGKey(3)))
    np.testing.assert_array_equal(tr["bc_action"][..., :2], tr["rule"][..., :2])
    assert np.all(tr["bc_action"][..., 2] >= tr["rule"][..., 2])
    held = (tr["bc_action"][..., 2] == 1) & (tr["rule"][..., 2] == 0)
    fired = tr["rule"][..., 2] == 1
    assert fired.sum() >= 1 and held.sum() > 10 * fired.sum(), (fired.sum(), held.sum())  # ~100 reload steps a shot


# --- imitation that steps aside (docs/temporal_phasing.md) ------------------------------------------
def test_filtered_bc_equals_numpy_and_is_zero_where_the_policys_own_action_had_the_higher_advantage():
    params, batch = _imitation_batch(np.random.default_rng(21))
    with jax.enable_x64(True):
        jp, jb = jax.tree.map(jnp.asarray, (params, batch))
        loss = lambda p: temporal_loss(p, _apply, jb, 0.3, 0.5, 0.0, jnp.float64(1e-3), True, True,
                                       demo_loss="filtered_bc", imitation_coef=0.7, imitation_steps="all")
        _, m = loss(jp)
        # the imitation term's gradient alone: the full loss minus the same loss without the term
        plain = lambda p: temporal_loss(p, _apply, jb, 0.3, 0.5, 0.0, jnp.float64(1e-3), True, True)[0]
        g = jax.grad(lambda p: loss(p)[0] - plain(p))(jp)
    logp = _numpy_logp(params, batch["bc_action"])
    rl, raw = 1.0 - batch["demo"], batch["advantage"]
    keep = 1.0 - rl * (raw > 0)
    np.testing.assert_allclose(float(m["imitation_loss"]), -0.7 * np.sum(keep * logp) / len(logp), rtol=1e-10)
    aside = (rl > 0) & (raw > 0)  # the RL policy acted and its action beat the critic: no pull to the label
    assert aside.sum() > 5 and (~aside).sum() > 5
    grad = np.abs(np.asarray(g["means"])).sum(-1) + np.abs(np.asarray(g["logits"])).sum(-1)
    assert np.all(grad[aside] == 0.0) and np.all(grad[~aside] > 0.0)


def test_pg_coef_zero_leaves_the_imitation_value_and_entropy_terms_only():
    params, batch = _imitation_batch(np.random.default_rng(22))
    with jax.enable_x64(True):
        jp, jb = jax.tree.map(jnp.asarray, (params, batch))
        loss, m = temporal_loss(jp, _apply, jb, 0.3, 0.5, 0.01, jnp.float64(1e-3), True, True, demo_loss="bc",
                                imitation_coef=2.0, imitation_steps="all", pg_coef=0.0)
    assert abs(float(m["pg_loss"])) > 1e-3  # computed and logged, but not in the loss
    parts = {k: float(m[k]) for k in ("imitation_loss", "v_loss", "entropy")}
    np.testing.assert_allclose(float(loss), parts["imitation_loss"] + 0.5 * parts["v_loss"] - 0.01 * parts["entropy"],
                               rtol=1e-12)


def test_imitation_scale_by_hand():
    from jaxphase.temporal.algorithm import imitation_scale

    t = TemporalConfig(imitation_decay="after_beta_1", imitation_decay_iterations=200, imitation_decay_floor=0.25)
    got = [float(imitation_scale(jnp.asarray(k), t)) for k in (0, 100, 200, 400)]
    np.testing.assert_allclose(got, [1.0, 0.625, 0.25, 0.25])
    assert imitation_scale(jnp.asarray(50), TemporalConfig()) == 1.0  # no decay: the coefficient held


def test_the_annealed_coefficient_falls_to_zero_over_its_iterations_at_beta_one_in_a_run():
    """beta 1 from the start (PPO + BC anneal), decay over 4 iterations: after iteration i the coefficient is
    2 x (1 - i / 4), so the imitation term is exactly 0 from the fourth iteration on; before the decay starts
    (beta 0) it is held."""
    def run(beta_init):
        raw = {**TINY, "method": "temporal", "env": {**TINY["env"], "horizon": 64},
               "ppo": {**TINY["ppo"], "total_steps": 192 * 6},
               "temporal": {"beta_init": beta_init, "window": 10_000, "demo_loss": "bc", "imitation_coef": 2.0,
                            "bc_target": "rule_intent", "imitation_steps": "all", "imitation_decay": "after_beta_1",
                            "imitation_decay_iterations": 4},
               "run": {"chunk_iterations": 6}}
        trainer = make_train(config_from_dict(raw))
        _, metrics = jax.jit(trainer.chunk)(trainer.init(jax.random.PRNGKey(0)))
        return np.asarray(metrics["imitation_scale"]), np.asarray(metrics["imitation_loss"])

    scale, imitation = run(1.0)
    np.testing.assert_allclose(scale, [0.75, 0.5, 0.25, 0.0, 0.0, 0.0])
    assert np.all(imitation[:3] > 0) and np.all(imitation[3:] == 0.0)
    held, _ = run(0.0)  # beta never reaches 1 here (window 10,000 episodes)
    np.testing.assert_allclose(held, 1.0)
