"""Issue 22's off-policy learners: HER relabelling, the Q-filter, TD3's smoothing and delays, SAIL's teacher
swap, a learning signal of DDPG + demonstrations, exact resume and bad configs."""

from __future__ import annotations

import json
import shutil

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import envs  # noqa: F401  (before brax: MuJoCo picks its GL backend on first import)
from envs.pyflags.dynamics import appendix_to_unit, unit_to_appendix
from jaxphase.checkpoint import Checkpoints
from jaxphase.cli import main
from jaxphase.config import config_from_dict
from jaxphase.driver import run_training
from jaxphase.evaluate import evaluate
from jaxphase.offpolicy import her, losses, replay, sail
from jaxphase.offpolicy.train import make_train

PICK = {"name": "fetch-pick-and-place", "reward_form": "paper", "backend": "mujoco"}
TINY_HER = {"method": "her_demos", "env": PICK,
            "offpolicy": {"num_envs": 2, "updates": 8, "batch_size": 64, "buffer_size": 2000, "hidden": [32, 32],
                          "total_steps": 100 * 4},
            "her": {"demo_episodes": 8, "demo_batch_size": 16},
            "run": {"seeds": 2, "chunk_iterations": 1, "checkpoint_every": 1}}
TINY_SAIL = {"method": "sail", "env": {"name": "pyflags", "horizon": 32, "action_space": "unit"},
             "offpolicy": {"num_envs": 2, "updates": 1, "batch_size": 16, "buffer_size": 640, "hidden": [16, 16],
                           "total_steps": 64 * 2},
             "sail": {"demo_episodes": 2, "demo_buffer_size": 96, "teacher_batch_size": 4, "disc_hidden": [8],
                      "disc_steps": 1},
             "run": {"seeds": 1, "chunk_iterations": 1}}


def _cfg(base: dict, **sections):
    raw = json.loads(json.dumps(base))
    for name, values in sections.items():
        raw.setdefault(name, {}).update(values)
    return config_from_dict(raw)


# --- HER -----------------------------------------------------------------------------------------------------
SLICES = {"achieved_goal": (0, 2), "desired_goal": (2, 4)}


def _reward(achieved, desired):  # the hand rule the tests relabel with: 0 within 0.5, else -1
    return -(jnp.linalg.norm(achieved - desired, axis=-1) > 0.5).astype(jnp.float32)


def _marked_buffer(n_episodes=3, horizon=5):
    """obs[e, t] = (achieved x = 100 e + t, achieved y = 0, desired = (-1, -1), marker = 100 e + t)."""
    e, t = np.meshgrid(np.arange(n_episodes), np.arange(horizon + 1), indexing="ij")
    mark = (100 * e + t).astype(np.float32)
    obs = np.stack([mark, 0 * mark, -1 + 0 * mark, -1 + 0 * mark, mark], -1)
    episodes = {"obs": jnp.asarray(obs), "action": jnp.zeros((n_episodes, horizon, 1)),
                "reward": jnp.full((n_episodes, horizon), -1.0), "terminal": jnp.zeros((n_episodes, horizon)),
                "length": jnp.full((n_episodes,), horizon, jnp.int32)}
    return replay.from_episodes(episodes)


def test_relabel_writes_the_goal_and_recomputes_the_reward_by_hand():
    batch = {"obs": jnp.array([[0.0, 0, 9, 9, 0], [1, 0, 9, 9, 1]]),
             "next_obs": jnp.array([[1.0, 0, 9, 9, 1], [2, 0, 9, 9, 2]]),
             "reward": jnp.array([-1.0, -1.0]), "action": jnp.zeros((2, 1)), "terminal": jnp.zeros(2)}
    out = her.relabel(batch, jnp.array([[1.2, 0.0], [5.0, 5.0]]), jnp.array([True, False]), SLICES, _reward)
    np.testing.assert_array_equal(out["obs"][:, 2:4], np.float32([[1.2, 0.0], [9, 9]]))
    np.testing.assert_array_equal(out["next_obs"][:, 2:4], np.float32([[1.2, 0.0], [9, 9]]))
    np.testing.assert_array_equal(out["obs"][:, [0, 1, 4]], batch["obs"][:, [0, 1, 4]])  # nothing else moves
    # row 0: next achieved (1, 0) is 0.2 from the new goal -> 0; row 1 keeps (9, 9), 7+ away -> -1
    np.testing.assert_array_equal(out["reward"], [0.0, -1.0])


def test_future_goals_come_from_later_steps_of_the_same_episode():
    buf = _marked_buffer()
    out = jax.jit(lambda k: her.sample_her(buf, k, 4000, 4, SLICES, _reward))(jax.random.PRNGKey(0))
    mark = np.asarray(out["obs"][:, 4])
    e, t = mark // 100, mark % 100
    goal = np.asarray(out["obs"][:, 2])
    relabelled = goal != -1.0
    assert abs(relabelled.mean() - her.future_p(4)) < 0.03  # 0.8 for k = 4
    t_future = goal[relabelled] - 100 * e[relabelled]
    assert np.all((t_future >= t[relabelled] + 1) & (t_future <= 5))  # a later step, same episode, <= length
    assert set(np.unique(t_future - t[relabelled])) == {1, 2, 3, 4, 5}
    np.testing.assert_array_equal(out["next_obs"][:, 2:4], out["obs"][:, 2:4])
    # hand reward: the goal achieved at t + 1 is the next achieved goal (0); any other goal is >= 1 away (-1)
    expected = np.where(relabelled & (goal == mark + 1), 0.0, -1.0)
    np.testing.assert_array_equal(out["reward"], expected)


def test_fetch_goal_slices_and_reward_range_match_gymnasium_layout():
    from envs.fetch.env import make_fetch

    env = make_fetch("pick-and-place", backend="mujoco", reward_form="paper")
    state = env.reset(jax.random.PRNGKey(0))
    d = env.observation_dict(state)
    a, g = env.goal_slices["achieved_goal"], env.goal_slices["desired_goal"]
    np.testing.assert_array_equal(state.obs[a[0]:a[1]], d["achieved_goal"])
    np.testing.assert_array_equal(state.obs[g[0]:g[1]], d["desired_goal"])
    assert env.reward_range == (0.0, 1.0)


# --- losses --------------------------------------------------------------------------------------------------
def test_q_filter_masks_exactly_where_the_demo_action_is_not_valued_higher():
    q_demo = jnp.array([1.0, 2.0, 3.0, 2.0, -1.0])
    q_pi = jnp.array([2.0, 2.0, 1.0, 1.999, -1.5])
    mask = losses.q_filter(q_demo, q_pi)
    np.testing.assert_array_equal(mask, [0, 0, 1, 1, 1])  # Q(s, a_d) <= Q(s, pi(s)) is masked, ties included
    pi = jnp.array([[0.0, 0.0]] * 5)
    demo = jnp.array([[1.0, 0.0], [0.0, 2.0], [0.5, 0.5], [1.0, 1.0], [0.0, 3.0]])
    # sum of the kept rows' squared errors: 0.5 + 2 + 9
    assert float(losses.bc_loss(pi, demo, mask)) == pytest.approx(11.5)


def test_td_target_clips_to_the_return_range():
    bounds = losses.return_bounds((0.0, 1.0), 0.98)
    assert bounds == pytest.approx((0.0, 50.0))
    target = losses.td_target(jnp.array([1.0, 0.0, 1.0]), jnp.array([0.0, 0.0, 1.0]), jnp.array([60.0, -3.0, 60.0]),
                              0.98, bounds)
    np.testing.assert_allclose(target, [50.0, 0.0, 1.0])  # clipped above, clipped below, terminal: r alone


def test_td3_target_smoothing_is_clipped_noise_inside_the_action_box():
    a = jnp.array([[0.0, 0.95, -1.0]] * 2000)
    out = losses.smoothed_action(a, jax.random.PRNGKey(1), 0.2, 0.5)
    diff = np.asarray(out - a)
    assert np.all(np.abs(diff) <= 0.5 + 1e-6) and np.all(np.abs(out) <= 1.0)
    assert np.std(diff[:, 0]) == pytest.approx(0.2, rel=0.1) and np.abs(diff[:, 0]).max() > 0.45
    np.testing.assert_array_equal(losses.smoothed_action(a, jax.random.PRNGKey(1), 0.0, 0.5), a)


@pytest.fixture(scope="module")
def sail_trainer():
    trainer = make_train(_cfg(TINY_SAIL))
    return trainer, jax.jit(trainer.iteration)


def test_td3_updates_actor_and_targets_every_policy_delay_steps(sail_trainer):
    trainer, iteration = sail_trainer
    s0 = trainer.init(jax.random.PRNGKey(0))
    s1, _ = iteration(s0)  # gradient step 0: critic, actor and targets move
    s2, _ = iteration(s1)  # step 1: only the critic moves
    same = lambda a, b: all(np.array_equal(x, y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))
    assert not same(s0.critic, s1.critic) and not same(s0.actor, s1.actor)
    assert not same(s0.actor_target, s1.actor_target) and not same(s0.critic_target, s1.critic_target)
    assert not same(s1.critic, s2.critic)
    assert same(s1.actor, s2.actor) and same(s1.actor_target, s2.actor_target) and same(s1.critic_target, s2.critic_target)
    assert int(s2.updates) == 2
    tau = trainer.config.offpolicy.polyak
    mix = jax.tree.map(lambda t, s: tau * t + (1.0 - tau) * s, s0.actor_target, s1.actor)
    for x, y in zip(jax.tree.leaves(mix), jax.tree.leaves(s1.actor_target)):
        np.testing.assert_allclose(x, y, rtol=1e-6)


# --- SAIL's teacher buffer -----------------------------------------------------------------------------------
def _episodes_with_returns(returns):
    r = jnp.asarray(returns, jnp.float32)[:, None]
    n = r.shape[0]
    return {"obs": jnp.broadcast_to(r[:, :, None], (n, 2, 1)), "action": jnp.zeros((n, 1, 1)), "reward": r,
            "terminal": jnp.zeros((n, 1)), "length": jnp.ones((n,), jnp.int32)}


def test_sail_teacher_takes_episodes_that_beat_its_worst_on_a_return_stream():
    teacher = replay.insert(replay.create(3, 1, 1, 1), _episodes_with_returns([1.0, 3.0]))
    teacher, taken = sail.replace_worse(teacher, _episodes_with_returns([0.0, 2.0]))  # 0 < 1 stays out; 2 fills
    assert int(taken) == 1 and int(teacher.count) == 3
    np.testing.assert_array_equal(teacher.ret, [1.0, 3.0, 2.0])
    teacher, taken = sail.replace_worse(teacher, _episodes_with_returns([5.0, 4.0, 1.5, 3.0]))
    # 5 replaces 1, 4 replaces 2, 1.5 < 3 and 3 = 3 (a tie) stay out
    assert int(taken) == 2
    np.testing.assert_array_equal(teacher.ret, [5.0, 3.0, 4.0])
    np.testing.assert_array_equal(teacher.obs[:, 0, 0], [5.0, 3.0, 4.0])  # the whole episode moved with its return


def test_appendix_actions_map_into_the_unit_space_and_back():
    a = jnp.array([[-0.3, 0.0, 1.0], [1.0, 1.0, 0.0], [0.25, 0.5, 1.0]])
    u = appendix_to_unit(a)
    assert np.all(np.abs(u) <= 1.0)
    np.testing.assert_allclose(unit_to_appendix(u), a, atol=1e-7)


# --- learning signal, resume, errors -------------------------------------------------------------------------
def test_ddpg_with_demonstrations_learns_the_demonstrators_actions():
    cfg = _cfg(TINY_HER, offpolicy={"updates": 40}, her={"bc_coef": 0.05})
    trainer = make_train(cfg)
    demos = trainer.algorithm.shared
    states, actions = demos.obs[:, :-1].reshape(-1, demos.obs.shape[-1]), demos.action.reshape(-1, 4)
    error = jax.jit(lambda s: jnp.mean((trainer.act(s, states) - actions) ** 2))
    state = trainer.init(jax.random.PRNGKey(0))
    before = float(error(state))
    chunk = jax.jit(trainer.chunk)
    for _ in range(3):
        state, metrics = chunk(state)
    after = float(error(state))
    assert after < 0.6 * before, (before, after)
    assert np.all(np.isfinite(metrics["critic_loss"]))
    assert 0.0 <= float(metrics["q_filter_kept"][-1]) <= 1.0


def test_exact_resume_and_eval_of_an_offpolicy_run(tmp_path):
    cfg = _cfg(TINY_HER)
    straight = tmp_path / "straight"
    run_training(cfg, straight, show_progress=False)
    cut = tmp_path / "cut"
    shutil.copytree(straight, cut)
    shutil.rmtree(cut / "checkpoints" / "4")
    shutil.rmtree(cut / "checkpoints" / "3")
    run_training(cfg, cut, resume=True, show_progress=False)
    rows = lambda d: [r.split(",")[:-1] for r in (d / "metrics.csv").read_text().splitlines()]  # wall_s differs
    assert rows(cut) == rows(straight)
    trainer = make_train(cfg)
    like = jax.eval_shape(trainer.init_seeds, jax.random.split(jax.random.PRNGKey(0), 2))
    (step_a, a), (step_b, b) = (Checkpoints(d / "checkpoints").restore_latest(like) for d in (straight, cut))
    assert step_a == step_b == 4
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(x, y)
    result = evaluate(cut, episodes=2)
    assert result.episodes == 2 and 0.0 <= result.success <= 1.0


@pytest.mark.parametrize("edit, needle", [
    (lambda c: c["her"].update(relabel="past"), "her.relabel"),
    (lambda c: c["env"].update(name="pyflags", action_space="unit"), "her.relabel='future'"),
    (lambda c: (c.update(method="sail"), c["env"].update(name="pyflags")), "env.action_space='appendix'"),
    (lambda c: c["her"].update(demo_batch_size=64), "her.demo_batch_size=64"),
    (lambda c: c["offpolicy"].update(polyak=1.0), "offpolicy.polyak"),
    (lambda c: c["env"].update(name="pyflags-reach"), "env.name"),
])
def test_bad_offpolicy_configs_exit_2_naming_the_key(tmp_path, capsys, edit, needle):
    import yaml

    raw = json.loads(json.dumps(TINY_HER))
    for section in ("offpolicy", "her", "env"):
        raw.setdefault(section, {})
    edit(raw)
    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(raw))
    assert main(["train", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "Traceback" not in err and len(err.splitlines()) == 1


def test_init_from_is_refused_for_offpolicy_methods(tmp_path, capsys):
    import yaml

    path = tmp_path / "cfg.yaml"
    path.write_text(yaml.safe_dump(json.loads(json.dumps(TINY_HER))))
    assert main(["train", str(path), "--out", str(tmp_path / "out"), "--init-from", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "--init-from" in err and "her_demos" in err and len(err.splitlines()) == 1
