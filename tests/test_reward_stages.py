"""Issue 21's parts of reward phasing: chained stages (--init-from), the warm start (BC, value pretraining,
DAgger), the discriminator's options, the w_init schedule, shared demonstrations, and their errors."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxphase.cli import main
from jaxphase.config import ConfigError, RewardConfig, config_from_dict
from jaxphase.driver import run_pretrain, run_training
from jaxphase.onpolicy.train import make_train
from jaxphase.pretrain import pretrain_seeds, returns_to_go, split_episodes
from jaxphase.reward import discriminator as irl
from jaxphase.reward import schedule as phase
from jaxphase.reward.demonstrations import collect, save
from jaxphase.stages import load_run

PICK = {"name": "fetch-pick-and-place", "reward_form": "paper", "backend": "mujoco"}
TINY = {"method": "reward", "env": PICK, "network": {"hidden": [16, 16]},
        "ppo": {"num_envs": 4, "unroll_length": 8, "num_minibatches": 2, "update_epochs": 1, "total_steps": 32 * 3},
        "reward": {"disc_hidden": [16], "demo_episodes": 4, "disc_minibatches": 2, "update_every": 1000},
        "run": {"seeds": 2, "chunk_iterations": 1, "checkpoint_every": 1}}


def _cfg(**sections):
    raw = json.loads(json.dumps(TINY))
    for name, values in sections.items():
        if isinstance(values, dict):
            raw.setdefault(name, {}).update(values)
        else:
            raw[name] = values
    return config_from_dict(raw)


# --- chained stages ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def chained(tmp_path_factory):
    """Runs of TINY (Fetch on MuJoCo C, whose programs JAX's persistent cache never keeps: each run compiles):
    3 iterations in one run, 2 iterations ("first"), then 1 more from it with --init-from ("second")."""
    root = tmp_path_factory.mktemp("chained")
    batch = 32
    full = run_training(_cfg(ppo={"total_steps": 3 * batch}), root / "full", show_progress=False)
    run_training(_cfg(ppo={"total_steps": 2 * batch}), root / "first", show_progress=False)
    run_training(_cfg(ppo={"total_steps": 1 * batch}), root / "second", show_progress=False, init_from=root / "first")
    assert full.iterations == 3
    return root


def test_init_from_restores_every_part_n_plus_m_equals_n_then_m(chained, tmp_path):
    """3 iterations in one run = 2 iterations, then 1 more with --init-from (the schedule does not move:
    update_every 1000), bit for bit: parameters, optimiser, observation statistics, discriminator, env states."""
    batch = 32
    _, a, _ = load_run(chained / "full")
    _, b, _ = load_run(chained / "second")
    for part in ("params", "opt_state", "obs_stats", "env_state", "rng"):
        for x, y in zip(jax.tree.leaves(getattr(a, part)), jax.tree.leaves(getattr(b, part))):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=part)
    for x, y in zip(jax.tree.leaves((a.schedule.disc_params, a.schedule.disc_opt_state)),
                    jax.tree.leaves((b.schedule.disc_params, b.schedule.disc_opt_state))):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    note = json.loads((chained / "second" / "init_from.json").read_text())
    assert note["checkpoint"] == 2 and "disc_params" in note["taken"]
    # The new config's schedule: a later stage starting at w = 0.55 (the authors' chain) starts there.
    run_training(_cfg(ppo={"total_steps": batch}, reward={"w_init": 0.55}), tmp_path / "third",
                 show_progress=False, init_from=chained / "second")
    _, c, _ = load_run(tmp_path / "third")
    w = 1.0 - np.asarray(jax.vmap(lambda s: phase.beta(s, RewardConfig(w_init=0.55)))(c.schedule.phase))
    np.testing.assert_allclose(w, 0.55, atol=1e-6)


def test_init_from_refuses_other_envs_networks_and_non_runs_in_one_line(chained, tmp_path, capsys):
    src = chained / "first"  # a run of TINY
    with pytest.raises(ConfigError, match="network"):
        run_training(_cfg(network={"hidden": [8, 8]}), tmp_path / "dst", show_progress=False, init_from=src)
    code = main(["train", "configs/fetch-slide/reward_cpu.yaml", "--quiet", "--out", str(tmp_path / "x"),
                 "--init-from", str(src)])
    err = capsys.readouterr().err
    assert code == 2 and "trained on env 'fetch-pick-and-place'" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    code = main(["train", "configs/fetch-slide/reward_cpu.yaml", "--quiet", "--out", str(tmp_path / "y"),
                 "--init-from", str(tmp_path)])
    assert code == 2 and "not a run directory" in capsys.readouterr().err
    # refused from the configs alone, before the new run made its directory, demonstrations or programs
    assert not any((tmp_path / d).exists() for d in ("dst", "x", "y"))


def test_a_resumed_run_does_not_read_its_init_from_source_again(chained, tmp_path, monkeypatch):
    """The early --init-from check applies where the source is used: a fresh run (refused at once if the source is
    gone), not a resumed one with checkpoints (it continues from its own; the source may be gone by then)."""
    import shutil

    import jaxphase.driver

    class Built(Exception):
        pass

    def make_trainer(*args, **kwargs):  # the check passed: the run would go on to build its trainer
        raise Built

    monkeypatch.setattr(jaxphase.driver, "make_trainer", make_trainer)
    resumed = tmp_path / "second"
    shutil.copytree(chained / "second", resumed)
    cfg = _cfg(ppo={"total_steps": 32})
    with pytest.raises(Built):
        run_training(cfg, resumed, resume=True, show_progress=False, init_from=tmp_path / "gone")
    with pytest.raises(ConfigError, match="not a run directory"):
        run_training(cfg, tmp_path / "fresh", show_progress=False, init_from=tmp_path / "gone")


# --- the warm start -----------------------------------------------------------------------------------------
def test_returns_to_go_and_episode_split_by_hand():
    r = np.array([0, 1, 1, 0, 0, 1], np.float32)  # two episodes of 3 steps
    np.testing.assert_allclose(returns_to_go(r, 2, 0.5), [0 + 0.5 * (1 + 0.5), 1.5, 1.0, 0.25, 0.5, 1.0])
    with pytest.raises(ConfigError, match="equal episodes"):
        returns_to_go(r, 4, 0.5)
    train, held = split_episodes(10, 0.2, jax.random.PRNGKey(0))
    assert len(held) == 2 and len(train) == 8 and set(train) | set(held) == set(range(10))


def test_behaviour_cloning_lowers_the_action_error_on_held_out_demonstration_states():
    cfg = _cfg(pretrain={"bc_steps": 300, "value_steps": 300, "batch_size": 256, "holdout": 0.25,
                         "learning_rate": 3e-3},
               reward={"demo_episodes": 16}, run={"seeds": 1})
    trainer = make_train(cfg)
    state = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), 1))
    new, m = pretrain_seeds(trainer, state, trainer.demonstrations, cfg.pretrain, 0)
    assert m["heldout_transitions"] == 4 * 50
    assert m["heldout_action_mse_after"] < 0.35 * m["heldout_action_mse_before"]
    assert m["heldout_value_mse_after"] < 0.5 * m["heldout_value_mse_before"]
    np.testing.assert_allclose(np.asarray(new.params["params"]["log_std"]), cfg.pretrain.log_std)
    # The observation statistics start from the demonstrations', and the optimiser state is fresh.
    assert float(new.obs_stats.count[0]) == 12 * 50


def test_dagger_rounds_label_the_clones_states_and_raise_its_success():
    """3 DAgger rounds after a short BC: the clone's per-step success (mean action) goes up from where BC left
    it, on a task where BC alone plays at the zero-action floor (docs/results.md, the warm start pilot); with
    dagger_keep best, the parameters kept are those of the best measured clone."""
    cfg = _cfg(network={"hidden": [64, 64]}, reward={"demo_episodes": 64},
               pretrain={"bc_steps": 600, "batch_size": 512, "learning_rate": 3e-3, "dagger_rounds": 3,
                         "dagger_episodes": 64, "dagger_steps": 600, "dagger_keep": "best"}, run={"seeds": 1})
    trainer = make_train(cfg)
    state = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), 1))
    _, m = pretrain_seeds(trainer, state, trainer.demonstrations, cfg.pretrain, 0)
    curve = m["dagger_step_success"]
    assert len(curve) == 4
    assert curve[-1] > curve[0] + 0.05, curve
    assert m["dagger_kept_per_seed"] == [int(np.argmax(curve))] and m["dagger_keep"] == "best"


def test_keep_better_takes_the_higher_success_and_the_earlier_on_a_tie():
    from jaxphase.pretrain import keep_better

    best = (jnp.asarray(0.3), jnp.asarray(1), {"w": jnp.ones(2)})
    higher = keep_better(best, (jnp.asarray(0.4), jnp.asarray(2), {"w": jnp.zeros(2)}))
    assert int(higher[1]) == 2 and float(higher[0]) == np.float32(0.4) and not np.asarray(higher[2]["w"]).any()
    tie = keep_better(best, (jnp.asarray(0.3), jnp.asarray(3), {"w": jnp.zeros(2)}))
    assert int(tie[1]) == 1 and np.asarray(tie[2]["w"]).all()


def test_pretrain_command_writes_a_warm_start_that_train_starts_from(tmp_path, capsys):
    cfg = _cfg(pretrain={"bc_steps": 20, "value_steps": 20, "batch_size": 64})
    summary = run_pretrain(cfg, tmp_path / "warm", show_progress=False)
    assert summary["demo_episodes"] == 4 and (tmp_path / "warm" / "demonstrations.npz").is_file()
    _, warm, step = load_run(tmp_path / "warm")
    assert step == 0
    ppo = _cfg(method="ppo", ppo={"total_steps": 32})
    run_training(ppo, tmp_path / "ppo", show_progress=False, init_from=tmp_path / "warm")
    first = json.loads((tmp_path / "ppo" / "init_from.json").read_text())
    assert first["method"] == "reward" and "disc_params" not in first["taken"]
    assert main(["pretrain", "configs/fetch-pick-and-place/reward_cpu.yaml", "--out", str(tmp_path / "n")]) == 2
    assert "pretrain.bc_steps and pretrain.value_steps are both 0" in capsys.readouterr().err


def test_a_demonstration_file_of_the_wrong_shape_is_refused_in_one_line(tmp_path, capsys):
    env, spec = __import__("jaxphase.envs_registry", fromlist=["make_env"]).make_env(_cfg().env)
    d = collect(env, spec, "fetch-pick-and-place", 2, env.horizon, jax.random.PRNGKey(0))
    bad = d.__class__(**{**d.__dict__, "obs": d.obs[:, :20], "next_obs": d.next_obs[:, :20]})
    save(bad, tmp_path / "bad.npz")
    for command in ("train", "pretrain"):
        extra = ["--set", "pretrain.bc_steps=10"] if command == "pretrain" else ["--quiet"]
        code = main([command, "configs/fetch-pick-and-place/reward_cpu.yaml", "--out", str(tmp_path / command),
                     "--set", f"reward.demo_file={tmp_path / 'bad.npz'}", *extra])
        err = capsys.readouterr().err
        assert code == 2 and "observations of size (20,), the env's are (31,)" in err, err
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


# --- the discriminator's options -------------------------------------------------------------------------
def test_label_smoothing_loss_by_hand():
    lp, ld = np.array([-1.0, 0.5, 2.0], np.float32), np.array([1.5, -0.3], np.float32)
    sp = lambda x: np.log1p(np.exp(x))
    e = 0.1
    want = np.mean((1 - e) * sp(lp) + e * sp(-lp)) + np.mean((1 - e) * sp(-ld) + e * sp(ld))
    np.testing.assert_allclose(float(irl.loss(jnp.asarray(lp), jnp.asarray(ld), e)), want, rtol=1e-6)
    np.testing.assert_allclose(float(irl.loss(jnp.asarray(lp), jnp.asarray(ld))), np.mean(sp(lp)) + np.mean(sp(-ld)),
                               rtol=1e-6)


def test_gradient_penalty_by_hand():
    """logit = a.s + (b.s')^2: d/ds = a, d/ds' = 2 (b.s') b, so the penalty is |a|^2 + 4 (b.s')^2 |b|^2."""
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=3).astype(np.float32), rng.normal(size=3).astype(np.float32)
    batch = {"obs": rng.normal(size=(5, 3)).astype(np.float32), "next_obs": rng.normal(size=(5, 3)).astype(np.float32),
             "log_pi": np.zeros(5, np.float32)}
    fn = lambda tr: jnp.dot(a, tr["obs"]) + jnp.dot(b, tr["next_obs"]) ** 2
    want = np.mean(a @ a + 4.0 * (batch["next_obs"] @ b) ** 2 * (b @ b))
    np.testing.assert_allclose(float(irl.gradient_penalty(fn, batch)), want, rtol=1e-5)


def test_grad_penalty_reaches_the_discriminator_update():
    disc = irl.Discriminator("airl", (8,), 0.9)
    rng = np.random.default_rng(1)
    mk = lambda: {"obs": rng.normal(size=(6, 4)).astype(np.float32), "next_obs": rng.normal(size=(6, 4)).astype(np.float32),
                  "action": np.zeros((6, 2), np.float32), "terminal": np.zeros(6, np.float32),
                  "log_pi": np.zeros(6, np.float32)}
    pol, demo = mk(), mk()
    params = disc.init(jax.random.PRNGKey(0), jax.tree.map(lambda x: x[0], pol), 0.0)
    import optax

    opt = optax.adam(1e-3)
    _, _, plain = irl.update(disc, opt, params, opt.init(params), pol, demo)
    _, _, gp = irl.update(disc, opt, params, opt.init(params), pol, demo, grad_penalty=10.0)
    logit = lambda tr: disc.apply(params, tr, tr["log_pi"])
    want = float(plain["disc_loss"]) + 10.0 * float(irl.gradient_penalty(logit, demo))
    np.testing.assert_allclose(float(gp["disc_loss"]), want, rtol=1e-5)


def test_replay_keeps_the_last_k_rollouts_and_draws_from_them():
    cfg = _cfg(reward={"disc_replay": 2}, run={"seeds": 1})
    trainer = make_train(cfg)
    algo = trainer.algorithm
    state = trainer.init(jax.random.PRNGKey(0))
    model = (state.params, state.obs_stats)
    sched = state.schedule
    shape = (cfg.ppo.unroll_length, cfg.ppo.num_envs)
    for i in range(3):  # rollouts filled with 1, 2, 3
        tr = {"obs": jnp.full(shape + (31,), i + 1.0), "next_obs": jnp.full(shape + (31,), i + 1.0),
              "action": jnp.zeros(shape + (4,)), "terminal": jnp.zeros(shape)}
        sched, _ = jax.jit(algo.post_update)(sched, tr, model, jax.random.PRNGKey(i), algo.shared)
    # slots = updates % 2: rollout 3 overwrote rollout 1 in slot 0; rollout 2 stays in slot 1
    np.testing.assert_array_equal(np.asarray(sched.replay["obs"][:, 0, 0]), [3.0, 2.0])


def test_w_init_and_the_authors_w_schedule_by_hand():
    """The authors' rule: w drops by 0.015 every update_every updates while w > 0.25, else by 0.01."""
    r = RewardConfig(w_init=0.55, alpha=0.015, late_beta=0.75, late_alpha=0.01, update_every=2)
    s, ws = phase.init_phase(), []
    for _ in range(50):
        ws.append(float(phase.weight(s, r)))
        s = phase.advance(s, r)
    w = np.array(ws[::2])
    assert w[0] == pytest.approx(0.55)
    drops = -np.diff(w)
    above = w[:-1] > 0.25 + 1e-6
    np.testing.assert_allclose(drops[above], 0.015, atol=1e-6)
    np.testing.assert_allclose(drops[~above][:3], 0.01, atol=1e-6)
    assert float(phase.weight(phase.init_phase(), RewardConfig())) == 1.0  # the appendix: w starts at 1


def test_demonstrations_are_shared_not_copied_per_seed():
    cfg = _cfg(run={"seeds": 3}, reward={"demo_episodes": 6})
    trainer = make_train(cfg)
    m = trainer.demonstrations.size
    state = jax.eval_shape(trainer.init_seeds, jax.random.split(jax.random.PRNGKey(0), 3))
    assert not any(m in np.shape(x) for x in jax.tree.leaves(state.schedule))
    assert trainer.algorithm.shared["obs"].shape == (m, 31)
    lowered = jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, None))).lower(state, trainer.algorithm.shared)
    args = jax.tree.leaves(lowered.args_info[0][1], is_leaf=lambda x: hasattr(x, "shape"))
    demo_arg = [a for a in args if m in a.shape]
    assert demo_arg and all(a.shape[0] == m for a in demo_arg)  # unbatched: no seed axis


def test_new_reward_and_pretrain_keys_are_checked():
    for section, key, value in [("reward", "w_init", 1.5), ("reward", "disc_label_smoothing", 0.5),
                                ("reward", "disc_grad_penalty", -1.0), ("reward", "disc_replay", -1),
                                ("pretrain", "bc_steps", -1), ("pretrain", "holdout", 1.0),
                                ("pretrain", "log_std", 3.0), ("pretrain", "dagger_keep", "first")]:
        with pytest.raises(ConfigError, match=f"{section}.{key}="):
            _cfg(**{section: {key: value}})
    with pytest.raises(ConfigError, match="needs behaviour cloning first"):
        _cfg(pretrain={"dagger_rounds": 2})


def test_disc_update_before_reward_trains_before_relabel_and_not_after():
    trainer = make_train(_cfg(reward={"disc_update": "before_reward"}, run={"seeds": 1}))
    algo = trainer.algorithm
    assert algo.pre_relabel is not None
    state = trainer.init(jax.random.PRNGKey(0))
    model = (state.params, state.obs_stats)
    shape = (8, 4)
    tr = {"obs": jnp.ones(shape + (31,)), "next_obs": jnp.ones(shape + (31,)), "action": jnp.zeros(shape + (4,)),
          "terminal": jnp.zeros(shape), "reward": jnp.zeros(shape), "log_prob": jnp.zeros(shape)}
    after_post, _ = algo.post_update(state.schedule, tr, model, jax.random.PRNGKey(1), algo.shared)
    for x, y in zip(jax.tree.leaves(after_post.disc_params), jax.tree.leaves(state.schedule.disc_params)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))  # post_update only advances the phase
    assert int(after_post.phase.updates) == 1
    trained, met = algo.pre_relabel(state.schedule, tr, model, jax.random.PRNGKey(1), algo.shared)
    assert np.isfinite(float(met["disc_loss"]))
    moved = [not np.array_equal(np.asarray(x), np.asarray(y)) for x, y in
             zip(jax.tree.leaves(trained.disc_params), jax.tree.leaves(state.schedule.disc_params))]
    assert any(moved)
    new_tr, _ = algo.relabel(trained, tr, model, jax.random.PRNGKey(2))
    old_tr, _ = algo.relabel(state.schedule, tr, model, jax.random.PRNGKey(2))
    assert not np.allclose(np.asarray(new_tr["reward"]), np.asarray(old_tr["reward"]))


# --- reward.dense_until: the dense reward kept only until the sparse reward appears (issue 38) ----------------
def test_dense_until_target_reward_stops_the_dense_reward_for_good_by_hand():
    """w follows the schedule until the first rollout whose mean env reward reaches the level, then is 0 for
    good, the discriminator stops (beta 1); the appendix's schedule keeps its three-leaf state."""
    r = RewardConfig(w_init=1.0, alpha=0.1, update_every=1, late_phase=False, dense_until="target_reward",
                     dense_until_level=0.3)
    s, ws = phase.init_phase(r), []
    for reward in [0.1, 0.29, 0.0, 0.3, 0.0, 0.0]:
        s = phase.advance(phase.note_target_reward(s, jnp.float32(reward), r), r)
        ws.append(float(phase.weight(s, r)))
    np.testing.assert_allclose(ws, [0.9, 0.8, 0.7, 0.0, 0.0, 0.0], atol=1e-6)
    assert int(s.updates) == 6 and bool(s.stopped)
    plain = RewardConfig(w_init=1.0, alpha=0.1, update_every=1, late_phase=False)
    assert len(jax.tree.leaves(phase.init_phase(plain))) == 3  # appendix runs' checkpoints keep their structure
    assert phase.note_target_reward(phase.init_phase(plain), jnp.float32(9.0), plain) == phase.init_phase(plain)


def test_dense_until_target_reward_reads_the_rollouts_env_reward_in_post_update():
    cfg = _cfg(reward={"dense_until": "target_reward", "dense_until_level": 0.5, "w_init": 1.0}, run={"seeds": 1})
    trainer = make_train(cfg)
    algo = trainer.algorithm
    state = trainer.init(jax.random.PRNGKey(0))
    model, sched = (state.params, state.obs_stats), state.schedule
    shape = (cfg.ppo.unroll_length, cfg.ppo.num_envs)
    post = jax.jit(algo.post_update)
    ws = []
    for i, level in enumerate([0.0, 0.25, 0.75, 0.0]):  # the rollouts' mean env reward per step
        tr = {"obs": jnp.zeros(shape + (31,)), "next_obs": jnp.zeros(shape + (31,)), "action": jnp.zeros(shape + (4,)),
              "terminal": jnp.zeros(shape), "env_reward": jnp.full(shape, level)}
        sched, met = post(sched, tr, model, jax.random.PRNGKey(i), algo.shared)
        ws.append(float(phase.weight(sched.phase, cfg.reward)))
    assert ws[:2] == [1.0, 1.0] and ws[2:] == [0.0, 0.0]  # update_every 1000: only the stop moves w
    assert float(met["disc_active"]) == 0.0  # stopped at beta 1: the discriminator no longer trains


def test_dense_until_is_checked_by_name():
    with pytest.raises(ConfigError, match="reward.dense_until"):
        _cfg(reward={"dense_until": "sparse"})
