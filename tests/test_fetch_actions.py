"""Issue 23: what the Fetch env does with inputs gymnasium does not define, its three-argument `compute_reward`
and its success metrics. Both backends where the physics is involved; one compiled step per backend."""

from __future__ import annotations

import re

import numpy as np
import pytest

import fetch_support as fs

import jax
import jax.numpy as jnp

from envs.fetch import observation as fobs
from envs.fetch import rules
from envs.fetch.config import FetchConfig
from envs.fetch.env import Fetch, sanitize_action

BACKENDS = ("mujoco", "mjx")
NAN, INF = float("nan"), float("inf")
# One start state, one action per row. Rows 1-2 must step as row 0, row 4 as row 3 (non-finite -> 0).
ACTIONS = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [NAN, NAN, NAN, NAN],
    [INF, -INF, NAN, -INF],
    [0.0, -0.3, 0.7, -1.0],
    [NAN, -0.3, 0.7, -1.0],
    [0.0, 0.0, 0.0, 0.0],   # row 5: from a NaN physics state
    [0.0, 0.0, 0.0, 0.0],   # row 6: towards a NaN goal
], np.float32)
SAME_AS = {1: 0, 2: 0, 4: 3}
NAN_QPOS, NAN_GOAL = 5, 6
CLEAN = [0, 1, 2, 3, 4]


@pytest.fixture(scope="module", params=BACKENDS)
def stepped(request):
    """(env, states, after one step, after a second step of the same actions) for ACTIONS, one compile each."""
    env = Fetch(FetchConfig(task="pick-and-place", backend=request.param))
    n = len(ACTIONS)
    physics, goal = jax.jit(env.initial_physics)(jax.random.PRNGKey(4))
    physics = jax.tree.map(lambda x: jnp.broadcast_to(x, (n, *x.shape)), physics)
    physics = physics.replace(qpos=physics.qpos.at[NAN_QPOS].set(jnp.nan))
    goal = jnp.broadcast_to(goal, (n, 3)).at[NAN_GOAL].set(jnp.nan)
    states = jax.jit(jax.vmap(env.state_from_physics))(physics, goal)
    step = jax.jit(jax.vmap(env.step))
    actions = jnp.asarray(ACTIONS)
    once = step(states, actions)
    twice = step(once, actions)
    return env, states, once, twice


def _rows(state, i):
    return jax.tree.map(lambda x: np.asarray(x)[i], (state.pipeline_state, state.obs, state.reward))


def test_non_finite_action_steps_as_zero(stepped):
    _, _, once, twice = stepped
    for state in (once, twice):
        for row, same in SAME_AS.items():
            jax.tree.map(np.testing.assert_array_equal, _rows(state, row), _rows(state, same))


def test_state_stays_finite_after_non_finite_actions(stepped):
    _, _, once, twice = stepped
    for state in (once, twice):
        for leaf in jax.tree.leaves((state.pipeline_state, state.obs, state.reward, state.metrics)):
            assert np.isfinite(np.asarray(leaf)[CLEAN]).all()
    # and the actions moved the gripper: row 3 (a real move) differs from row 0 (zero action)
    assert np.abs(np.asarray(twice.obs)[3] - np.asarray(twice.obs)[0]).max() > 1e-3


def test_non_finite_positions_never_read_as_success(stepped):
    env, states, once, twice = stepped
    for state in (states, once, twice):
        ag = np.asarray(state.pipeline_state.readout.object_pos)
        g = np.asarray(state.pipeline_state.goal)
        bad = ~(np.isfinite(ag).all(-1) & np.isfinite(g).all(-1))
        assert bad[NAN_GOAL]
        if state is states:
            assert bad[NAN_QPOS]  # forward kinematics of NaN qpos (MuJoCo C resets NaN states in mj_step only)
        for value in (state.metrics["step_success"], state.metrics["final_success"], state.info["is_success"]):
            np.testing.assert_array_equal(np.asarray(value)[bad], 0.0)
        if state is not states:  # reset's reward is 0 by convention; a step's reward reads the goal
            np.testing.assert_array_equal(np.asarray(state.reward)[bad], -1.0)
        np.testing.assert_array_equal(np.asarray(env.compute_reward(ag, g))[bad], -1.0)


@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_reward_and_success_of_non_finite_goals(bad):
    near = jnp.asarray([[1.3, 0.7, 0.42], [1.3, 0.7, 0.42], [1.3, 0.7, 0.42]])
    ag = near.at[0, 1].set(bad)
    g = (near + 0.01).at[1, 2].set(bad)
    assert np.asarray(fobs.is_success(ag, g)).tolist() == [0.0, 0.0, 1.0]
    assert np.asarray(fobs.compute_reward(ag, g)).tolist() == [-1.0, -1.0, 0.0]
    assert np.asarray(fobs.compute_reward(ag, g, form="paper")).tolist() == [0.0, 0.0, 1.0]


@pytest.fixture(scope="module")
def plain_state():
    """One reset state (MuJoCo C: cheap); both backends' envs share the state's layout."""
    return jax.jit(Fetch(FetchConfig(task="pick-and-place", backend="mujoco")).reset)(jax.random.PRNGKey(0))


@pytest.fixture(scope="module", params=BACKENDS)
def any_env(request):
    return Fetch(FetchConfig(task="pick-and-place", backend=request.param))


@pytest.mark.parametrize("shape", [(3,), (5,), (), (1, 4), (2, 4)])
def test_wrong_action_shape_raises_at_trace_time(any_env, plain_state, shape):
    """The check runs before the physics is traced, so it costs nothing even on MJX; vmap checks per env."""
    env, state = any_env, plain_state
    message = rf"shape \(4,\).*got shape {re.escape(str(shape))}"
    with pytest.raises(ValueError, match=message):
        env.step(state, jnp.zeros(shape))
    with pytest.raises(ValueError, match=message):
        jax.jit(env.step)(state, jnp.zeros(shape))
    states = jax.tree.map(lambda x: jnp.stack([x, x]), state)
    with pytest.raises(ValueError, match=message):
        jax.vmap(env.step)(states, jnp.zeros((2, *shape)))


def test_batched_actions_pass_the_check_under_vmap(stepped):
    """A (B, 4) batch under vmap is B actions of shape (4,) (the fixture steps one per backend)."""
    _, states, once, _ = stepped
    assert np.asarray(once.obs).shape == (len(ACTIONS), 31)
    np.testing.assert_array_equal(np.asarray(once.pipeline_state.t), 1)
    a = sanitize_action(jnp.asarray([2.0, -3.0, NAN, 0.5]))
    assert a.dtype == jnp.float32 and np.asarray(a).tolist() == [1.0, -1.0, 0.0, 0.5]


@pytest.mark.parametrize("form", ["gymnasium", "paper"])
def test_compute_reward_three_arguments_matches_gymnasium(form):
    """gymnasium's compute_reward(achieved_goal, desired_goal, info) over leading batch dims (4, 125)."""
    env = Fetch(FetchConfig(task="pick-and-place", backend="mujoco", reward_form=form))
    g = fs.gym_env("pick-and-place")
    rng = np.random.default_rng(1)
    desired = rng.uniform(1.0, 1.6, (4, 125, 3)).astype(np.float32)
    direction = rng.normal(size=desired.shape)
    direction /= np.linalg.norm(direction, axis=-1, keepdims=True)
    achieved = (desired + direction * rng.uniform(0.0, 0.1, (4, 125, 1))).astype(np.float32)
    info = np.array([[{} for _ in range(125)] for _ in range(4)])  # what HER passes: one info per transition
    theirs = g.compute_reward(achieved, desired, info)
    theirs = theirs + 1.0 if form == "paper" else theirs  # the paper's 0/1 form
    ours = np.asarray(env.compute_reward(achieved, desired, info))
    assert ours.shape == theirs.shape == (4, 125) and ours.dtype == np.float32
    edge = np.abs(np.linalg.norm(achieved.astype(np.float64) - desired, axis=-1) - 0.05) < 1e-5
    assert (~edge).sum() > 450 and len(np.unique(theirs)) == 2
    np.testing.assert_array_equal(ours[~edge], theirs[~edge])
    np.testing.assert_array_equal(np.signbit(ours[~edge]), np.signbit(theirs[~edge]))  # -0.0 as gymnasium's
    # jittable (info as a pytree or None), and the two-argument call is the same
    np.testing.assert_array_equal(np.asarray(jax.jit(env.compute_reward)(achieved, desired, {})), ours)
    np.testing.assert_array_equal(np.asarray(env.compute_reward(achieved, desired)), ours)


def _policy(obs: jax.Array, use_rule: jax.Array) -> jax.Array:
    """The pick-and-place rule where use_rule, else the zero action (episodes that end in success or not)."""
    return jnp.where(use_rule[:, None], jax.vmap(rules.RULES["pick-and-place"])(obs), 0.0)


def test_success_metrics_over_an_episode():
    env = Fetch(FetchConfig(task="pick-and-place", backend="mujoco"))
    n = 8
    use_rule = jnp.arange(n) % 2 == 0

    def episode(keys):
        def body(s, _):
            s = jax.vmap(env.step)(s, _policy(s.obs, use_rule))
            return s, (s.metrics["step_success"], s.metrics["final_success"], s.info["is_success"])

        start = jax.vmap(env.reset)(keys)
        return start.metrics, jax.lax.scan(body, start, None, length=env.horizon)[1]

    start, (step, final, success) = (jax.tree.map(np.asarray, x) for x in jax.jit(episode)(
        jax.random.split(jax.random.PRNGKey(2), n)))
    assert set(start) >= {"step_success", "final_success"} and "success" not in start
    np.testing.assert_array_equal(start["final_success"], 0.0)
    np.testing.assert_array_equal(step, success)                     # step_success is info["is_success"]
    np.testing.assert_array_equal(step.sum(0), (success > 0).sum(0))  # its sum counts the successful steps
    np.testing.assert_array_equal(final[:-1], 0.0)                   # final_success: the horizon step only
    np.testing.assert_array_equal(final.sum(0), success[-1])
    assert set(final.sum(0).tolist()) == {0.0, 1.0}                  # both outcomes occur
    assert step.sum(0).max() > 1.0


def test_brax_evaluator_reports_step_count_and_final_rate():
    """Brax's own Evaluator: eval/episode_step_success = successful steps per episode, eval/episode_final_success
    = the share of episodes ending in success (checked against the raw env on the same resets)."""
    from brax.envs.wrappers import training as brax_training
    from brax.training import acting

    env = Fetch(FetchConfig(task="pick-and-place", backend="mujoco"))
    n, key = 8, jax.random.PRNGKey(5)
    use_rule = jnp.arange(n) % 2 == 0
    evaluator = acting.Evaluator(brax_training.wrap(env, episode_length=env.horizon),
                                 lambda params: lambda obs, k: (_policy(obs, params), {}), n, env.horizon, 1, key)
    metrics = evaluator.run_evaluation(use_rule, {})
    assert "eval/episode_success" not in metrics

    _, unroll_key = jax.random.split(key)  # the evaluator's reset keys

    def raw(keys):
        def body(s, _):
            s = jax.vmap(env.step)(s, _policy(s.obs, use_rule))
            return s, s.info["is_success"]

        return jax.lax.scan(body, jax.vmap(env.reset)(keys), None, length=env.horizon)[1]

    success = np.asarray(jax.jit(raw)(jax.random.split(unroll_key, n)))
    np.testing.assert_allclose(metrics["eval/episode_step_success"], success.sum(0).mean(), rtol=1e-6)
    np.testing.assert_allclose(metrics["eval/episode_final_success"], success[-1].mean(), rtol=1e-6)
    assert 0.0 < metrics["eval/episode_final_success"] < 1.0 < metrics["eval/episode_step_success"]
