"""Parity: the JAX simulator and the pymunk reference env play the same game, step for step.

20 seeds x 1,000 steps, with random blue actions and with the rule player driving blue; both envs get the
same random draws (respawn delays and headings, spawn headings). Every discrete event must be identical,
positions within 1e-3 px, headings within 1e-4 rad, observations within 1e-4.

The strict comparison runs the simulator in float64 (the same code under `jax.enable_x64`): in float32 a
position near x = 600 has a 6e-5 px grid, and a tank driving straight rounds the same way every step, so the
error grows linearly (2.4e-5 px per step, measured) and passes 1e-3 px after about 40 steps. The float32
build used for training is held to the same discrete events with a looser position bound.
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

from envs.pyflags import PyFlagsConfig
from envs.pyflags.reference import ReferencePyFlags, rule_action
from pyflags_support import EVENT_NAMES, JaxDrawSource, random_actions, recorder

SEEDS = 20
STEPS = 1000
CONFIG = PyFlagsConfig(horizon=STEPS)
F32_POS_TOL, F32_HEADING_TOL, F32_OBS_TOL = 0.5, 1e-3, 1e-3


def _angle_gap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs((a - b + np.pi) % (2 * np.pi) - np.pi)


@pytest.fixture(scope="module", params=["actions", "rules"])
def episodes(request):
    blue = request.param
    keys = jax.random.split(jax.random.PRNGKey(2024), SEEDS)
    actions = random_actions(np.random.default_rng(7), SEEDS, STEPS)
    with jax.enable_x64(True):
        records = jax.device_get(recorder(CONFIG, STEPS, blue)(keys, actions))
        draws = [JaxDrawSource(k, CONFIG, STEPS) for k in keys]
    assert records["pos"].dtype == np.float64
    return blue, draws, actions, records


def test_parity_every_step(episodes):
    check_parity(*episodes, pos_tol=1e-3, heading_tol=1e-4, obs_tol=1e-4)


def _heading_check(x, y, msg):
    raise AssertionError(f"heading gap {_angle_gap(x, y).max()} at {msg}")


EXACT_FIELDS = ("reward", "alive", "respawn_timer", "reload", "ghost", "flag_carried")


def check_parity(blue, draws, actions, rec, pos_tol, heading_tol, obs_tol):
    """Step the reference env along each recorded JAX episode and compare every step. The reference's values
    are gathered over the episode and compared as arrays (one numpy call a field, not one a step: the
    per-step asserts took about two thirds of this test's time); a failure names the first step that differs,
    with numpy's message for that step."""
    totals = {k: 0 for k in EVENT_NAMES}
    for n in range(SEEDS):
        env = ReferencePyFlags(CONFIG)
        env.reset(options={"draws": draws[n]})
        ref = {key: [] for key in (*(f"event_{k}" for k in EVENT_NAMES), *EXACT_FIELDS, "pos", "heading",
                                   "flag_pos", "obs")}
        for t in range(STEPS):
            action = rule_action(env, 0) if blue == "rules" else actions[n, t]
            obs, reward, terminated, truncated, info = env.step(action)
            for k in EVENT_NAMES:
                ref[f"event_{k}"].append(np.array(info[k]))
            ref["reward"].append(reward)
            for key in EXACT_FIELDS[1:] + ("pos", "heading", "flag_pos"):
                ref[key].append(np.array(getattr(env, key)))
            ref["obs"].append(np.array(obs))
            for i in range(2):  # active bullets as sets (the JAX ring has fewer, never-full slots)
                ours = rec["bullet_pos"][n, t, i][rec["bullet_active"][n, t, i]]
                theirs = env.bullet_pos[i][env.bullet_active[i]]
                where = f"blue={blue} seed={n} step={t}"
                assert len(ours) == len(theirs), f"bullets of tank {i} at {where}"
                if len(ours) and not np.all(np.abs(np.sort(ours, axis=0) - np.sort(theirs, axis=0)) <= pos_tol):
                    np.testing.assert_allclose(np.sort(ours, axis=0), np.sort(theirs, axis=0), atol=pos_tol, rtol=0,
                                               err_msg=where)
            assert not terminated and truncated == (t + 1 >= STEPS)
        got = {key: np.stack(values) for key, values in ref.items()}
        for key, a in got.items():
            b = rec[key][n]
            if key.startswith("event_") or key in EXACT_FIELDS:
                bad = (a != b).reshape(STEPS, -1).any(axis=1)
                check = lambda x, y, msg: np.testing.assert_array_equal(x, y, err_msg=msg)  # noqa: E731
            elif key == "heading":
                bad = ~(_angle_gap(a, b) < heading_tol).reshape(STEPS, -1).all(axis=1)
                check = _heading_check
            else:
                tol = obs_tol if key == "obs" else pos_tol
                bad = ~np.isclose(a, b, atol=tol, rtol=0, equal_nan=True).reshape(STEPS, -1).all(axis=1)
                check = lambda x, y, msg, tol=tol: np.testing.assert_allclose(x, y, atol=tol, rtol=0,  # noqa: E731
                                                                              err_msg=msg)
            if bad.any():
                t = int(np.argmax(bad))
                check(a[t], b[t], f"{key} at blue={blue} seed={n} step={t}")
        for k in EVENT_NAMES:
            totals[k] += int(got[f"event_{k}"].sum())
    # The comparison is only worth something if the games were eventful.
    assert totals["fired"] > 50 and totals["hit"] > 10 and totals["respawned"] > 10, totals
    print(blue, totals)


@pytest.mark.parametrize("blue", ["actions", "rules"])
def test_parity_float32(blue):
    """The float32 build (the training default) plays the same game: same events, positions close."""
    keys = jax.random.split(jax.random.PRNGKey(99), SEEDS)
    actions = random_actions(np.random.default_rng(8), SEEDS, STEPS)
    records = jax.device_get(recorder(CONFIG, STEPS, blue)(keys, actions))
    assert records["pos"].dtype == np.float32
    draws = [JaxDrawSource(k, CONFIG, STEPS) for k in keys]
    check_parity(blue, draws, actions, records, pos_tol=F32_POS_TOL, heading_tol=F32_HEADING_TOL, obs_tol=F32_OBS_TOL)


@pytest.mark.parametrize("field", ["pos", "event_hit", "heading"])
def test_check_parity_names_the_first_step_that_differs(episodes, field):
    """The array-wise comparison still fails on one wrong value, and names its seed and step."""
    blue, draws, actions, rec = episodes
    bad = dict(rec)
    bad[field] = rec[field].copy()
    if field == "event_hit":
        bad[field][0, 500] = ~bad[field][0, 500]
    elif field == "heading":
        bad[field][0, 500, 1] = np.nan
    else:
        bad[field][0, 500, 0, 0] += 0.01
    with pytest.raises(AssertionError, match=f"{field} at blue={blue} seed=0 step=500"):
        check_parity(blue, draws, actions, bad, pos_tol=1e-3, heading_tol=1e-4, obs_tol=1e-4)
