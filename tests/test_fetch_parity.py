"""Parity of the Fetch envs with gymnasium-robotics' FetchPickAndPlace-v4 / FetchSlide-v4 (both backends)."""

from __future__ import annotations

import numpy as np
import pytest

import fetch_support as fs

import jax
import jax.numpy as jnp
import mujoco

from envs.fetch import observation as fobs
from envs.fetch.env import settled_state

TASKS = ("pick-and-place", "slide")
BACKENDS = ("mujoco", "mjx")


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task", TASKS)
def test_observation_from_gym_states_matches(task, backend):
    """Our observation at gymnasium's physics states (arm moving, see fetch_support.probe_start_states)."""
    batch = fs.jax_batch(task, backend)
    theirs = np.stack([s["obs"] for s in batch["starts"]])
    assert np.abs(theirs[:, 6 + 14:6 + 25]).max() > 1e-4  # velocities are not all zero
    np.testing.assert_allclose(batch["probe_first_obs"], theirs, atol=1e-5, rtol=0)


def test_reward_and_success_match_gymnasium():
    g = fs.gym_env("pick-and-place")
    rng = np.random.default_rng(0)
    desired = rng.uniform(1.0, 1.6, (500, 3))
    # distances spread around the 0.05 threshold
    direction = rng.normal(size=(500, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    achieved = desired + direction * rng.uniform(0.0, 0.1, (500, 1))
    ours = np.asarray(fobs.compute_reward(jnp.asarray(achieved, jnp.float32), jnp.asarray(desired, jnp.float32)))
    theirs = g.compute_reward(achieved, desired, {})
    far_from_edge = np.abs(np.linalg.norm(achieved - desired, axis=1) - 0.05) > 1e-5
    np.testing.assert_array_equal(ours[far_from_edge], theirs[far_from_edge])
    assert ours.dtype == theirs.dtype == np.float32
    paper = np.asarray(fobs.compute_reward(jnp.asarray(achieved), jnp.asarray(desired), form="paper"))
    np.testing.assert_array_equal(paper[far_from_edge], theirs[far_from_edge] + 1.0)
    success = np.asarray(fobs.is_success(jnp.asarray(achieved), jnp.asarray(desired)))
    np.testing.assert_array_equal(success[far_from_edge], g._is_success(achieved, desired)[far_from_edge])


@pytest.mark.parametrize("task", TASKS)
def test_reset_distribution_matches_gymnasium(task):
    env, sample, _ = fs.compiled(task, "mujoco")
    spec = env.task
    n = 2000
    physics, goal = sample(jax.random.split(jax.random.PRNGKey(7), n))
    adr = settled_state(task)["object_qpos_adr"]
    ours_obj = np.asarray(physics.qpos)[:, adr:adr + 3]
    ours_goal = np.asarray(goal)
    g = fs.gym_env(task)
    gym_obj, gym_goal = np.zeros((n, 3)), np.zeros((n, 3))
    for i in range(n):
        obs, _ = g.reset(seed=i)
        gym_obj[i], gym_goal[i] = obs["achieved_goal"], obs["desired_goal"]
    ig = np.asarray(settled_state(task)["initial_grip"])
    height = settled_state(task)["height_offset"]
    for ours, theirs, centre, r in ((ours_obj[:, :2], gym_obj[:, :2], ig[:2], spec.obj_range),
                                    (ours_goal[:, :2], gym_goal[:, :2],
                                     ig[:2] + np.asarray(spec.target_offset[:2]), spec.target_range)):
        # same ranges (within a sample's reach of the bounds) and means within 4 standard errors
        assert np.all(ours >= centre - r - 1e-6) and np.all(ours <= centre + r + 1e-6)
        np.testing.assert_allclose(ours.min(0) - centre, theirs.min(0) - centre, atol=0.01)
        np.testing.assert_allclose(ours.max(0) - centre, theirs.max(0) - centre, atol=0.01)
        se = np.sqrt(ours.var(0) / n + theirs.var(0) / n)
        assert np.all(np.abs(ours.mean(0) - theirs.mean(0)) < 4 * se + 2e-3), (ours.mean(0), theirs.mean(0))
    # the rejection rule: never within 0.1 of the initial grip position
    assert np.linalg.norm(ours_obj[:, :2] - ig[:2], axis=1).min() >= 0.1
    # the goal's height: on the table, or in the air half the time (pick-and-place)
    lifted = ours_goal[:, 2] > height + 1e-6
    gym_lifted = gym_goal[:, 2] > gym_goal[:, 2].min() + 1e-6
    if spec.target_in_the_air:
        assert abs(lifted.mean() - gym_lifted.mean()) < 4 * np.sqrt(0.5 / n)
        assert ours_goal[:, 2].max() <= height + 0.45 + 1e-6
    else:
        assert not lifted.any() and not gym_lifted.any()
    # the object rests on the table: its height is gymnasium's, and it does not move when left alone
    np.testing.assert_allclose(ours_obj[:, 2], height, atol=1e-5)
    np.testing.assert_allclose(gym_obj[:, 2], height, atol=2e-3)


@pytest.mark.parametrize("task", TASKS)
def test_object_stays_on_table_after_reset(task):
    """Reset leaves the object at rest on the table: over the first step (the gripper starts >= 10 cm away
    and moves <= 5 cm) it neither sinks, rises nor slides."""
    batch = fs.jax_batch(task, "mujoco")
    start, head = batch["initial_obs"][fs.PROBES:], batch["episode_head"]
    height = settled_state(task)["height_offset"]
    np.testing.assert_allclose(start[:, 2], height, atol=1e-5)
    np.testing.assert_allclose(head[:, :, :3], np.broadcast_to(start[:, None, :3], head[:, :, :3].shape), atol=2e-4)


# The targets before contact: grip within 1 mm of gymnasium's, MJX within 1e-5 (m) of MuJoCo C.
# MJX meets them with envs.fetch.mjx_step (C's -Jdot qvel in the weld rows; plain mjx.step drifted 5.8 mm
# from C in 20 steps) and, on CPU, its physics in float64 (`FetchConfig.mjx_precision="auto"`), as MuJoCo C's;
# the state is rounded to float32 between env steps in both backends. In float32 physics the backends agreed to
# 3e-7 to 8e-7 m where the fingers stay clear of their joint stops but only to 6e-5 m (pick-and-place) and 9.5e-5 m
# (Slide) where a finger rests on its stop: the stop's limit row switches on and off from substep to substep,
# decided by the sign of a distance near 0 that float32 and float64 round apart (`python
# benchmarks/pilots/finger_stops.py`). With float64 physics every probe, resting stops included, is held to 1e-5 m.
GRIP_TOL = {"mujoco": 1e-3, "mjx": 1e-3}
BACKEND_GRIP_TOL = 1e-5  # the target


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task", TASKS)
def test_dynamics_before_contact_match_gymnasium(task, backend):
    batch = fs.jax_batch(task, backend)
    theirs = fs.gym_probe_grip(task, batch["starts"], batch["actions"])
    ours = batch["probe_obs"][:, :fs.PROBE_STEPS, 6:9]
    gap = np.abs(ours - theirs).max()
    print(f"{task} {backend}: grip vs gymnasium over {fs.PROBE_STEPS} steps: {gap * 1000:.3f} mm")
    assert gap < GRIP_TOL[backend], f"grip differs from gymnasium's by {gap * 1000:.3f} mm"


@pytest.mark.parametrize("task", TASKS)
def test_probe_fingers_rest_on_their_stops_only_where_intended(task):
    """The probes cover both regimes of the MJX-vs-C bound (MuJoCo C only, ~2 s): in CLEAR_PROBES the finger
    stops are touched at most once (an impact in the first step, on and off, where the start state has the
    fingers flying open), in the others the fingers rest on a stop and its row flickers (where float32 physics
    missed the bound)."""
    starts, actions = fs.probe_start_states(task), fs.probe_actions(task)
    switches = fs.finger_stop_switches(task, starts, actions)
    clear = np.isin(np.arange(fs.PROBES), _clear_probes(task))
    print(f"{task}: finger-stop switches per probe over {fs.PROBE_STEPS} steps: {switches.tolist()}")
    assert np.all(switches[clear] <= 2) and np.all(switches[~clear] >= 5), switches


def _clear_probes(task: str) -> tuple[int, ...]:
    return () if fs.TASKS[task].block_gripper else fs.CLEAR_PROBES


@pytest.mark.parametrize("task", TASKS)
def test_backends_agree_before_contact(task):
    c = fs.jax_batch(task, "mujoco")
    m = fs.jax_batch(task, "mjx")
    # the MJX batch is sharded over the child's devices (fetch_support): this is the split env against C
    if jax.default_backend() == "cpu":
        d = m["devices"]
        assert d["physics"] >= 2 and d["observations"] == d["physics"] and not d["replicated"], d
    first = np.abs(c["probe_first_obs"] - m["probe_first_obs"]).max()
    assert first < 1e-5, f"same state, different observation: {first:.2e}"  # kinematics agree exactly
    grips = (b["probe_obs"][:, :fs.PROBE_STEPS, 6:9] for b in (c, m))
    per_probe = np.abs(next(grips) - next(grips)).max(axis=(1, 2))
    clear = np.isin(np.arange(fs.PROBES), _clear_probes(task))
    where = f"MJX on {m['devices']['physics']} devices vs MuJoCo C grip over {fs.PROBE_STEPS} steps"
    print(f"{task}: {where}, per probe (m): {[f'{g:.1e}' for g in per_probe]}; "
          f"fingers clear of their stops: probes {np.flatnonzero(clear).tolist()}, the others rest on a stop")
    assert per_probe.max() < BACKEND_GRIP_TOL, f"MJX and MuJoCo C grips differ by {per_probe.max():.2e} m"


# The target: within 5 points of gymnasium, for each task and backend. Measured on this machine
# (2026-12-16; docs/fetch.md): Slide on MuJoCo C 0.257 over these 1,000 episodes; on MJX (float64 physics, 2 devices)
# 0.260 over these 200 and 0.244 over C's 1,000 (the engines agree on 84.9% of those episodes); gymnasium 0.287 over
# 600 (0.275 over 2,000 other seeds). With float32 physics MJX read 0.200 over these 200 and 0.212 over C's 1,000: a
# sliding puck hops on the table and, in float32, slides further. Slide is chaotic: a rounding-level change of the
# float32 step program moved MJX over these 200 from 0.275 to 0.200, hence C's 1,000 episodes here.
SUCCESS_TOL = 0.05


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("task", TASKS)
def test_demonstrator_success_matches_gymnasium(task, backend):
    ours = fs.jax_batch(task, backend)["success"]
    assert ours.shape[0] >= 200
    gym_final, gym_step = fs.gym_demo_success(task, fs.GYM_EPISODES[task])
    final = ours[:, -1].mean()
    print(f"{task} {backend}: final success {final:.3f} over {ours.shape[0]} episodes (per-step {ours.mean():.3f}); "
          f"gymnasium {gym_final:.3f} over {fs.GYM_EPISODES[task]} (per-step {gym_step:.3f})")
    assert abs(final - gym_final) <= SUCCESS_TOL, (task, backend, final, gym_final)
    expected = {"pick-and-place": (0.95, 1.0), "slide": (0.12, 0.40)}[task]  # Slide: the spec measured 0.12
    assert expected[0] <= final <= expected[1]
