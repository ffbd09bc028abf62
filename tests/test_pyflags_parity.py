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


def check_parity(blue, draws, actions, rec, pos_tol, heading_tol, obs_tol):
    totals = {k: 0 for k in EVENT_NAMES}
    for n in range(SEEDS):
        env = ReferencePyFlags(CONFIG)
        env.reset(options={"draws": draws[n]})
        for t in range(STEPS):
            action = rule_action(env, 0) if blue == "rules" else actions[n, t]
            obs, reward, terminated, truncated, info = env.step(action)
            where = f"blue={blue} seed={n} step={t}"
            for k in EVENT_NAMES:
                np.testing.assert_array_equal(info[k], rec[f"event_{k}"][n, t], err_msg=f"{k} at {where}")
                totals[k] += int(info[k].sum())
            assert reward == rec["reward"][n, t], where
            np.testing.assert_array_equal(env.alive, rec["alive"][n, t], err_msg=where)
            np.testing.assert_array_equal(env.respawn_timer, rec["respawn_timer"][n, t], err_msg=where)
            np.testing.assert_array_equal(env.reload, rec["reload"][n, t], err_msg=where)
            np.testing.assert_array_equal(env.ghost, rec["ghost"][n, t], err_msg=where)
            np.testing.assert_array_equal(env.flag_carried, rec["flag_carried"][n, t], err_msg=where)
            np.testing.assert_allclose(env.pos, rec["pos"][n, t], atol=pos_tol, rtol=0, err_msg=where)
            assert _angle_gap(env.heading, rec["heading"][n, t]).max() < heading_tol, where
            np.testing.assert_allclose(env.flag_pos, rec["flag_pos"][n, t], atol=pos_tol, rtol=0, err_msg=where)
            for i in range(2):  # active bullets as sets (the JAX ring has fewer, never-full slots)
                ours = rec["bullet_pos"][n, t, i][rec["bullet_active"][n, t, i]]
                ref = env.bullet_pos[i][env.bullet_active[i]]
                assert len(ours) == len(ref), f"bullets of tank {i} at {where}"
                np.testing.assert_allclose(
                    np.sort(ours, axis=0), np.sort(ref, axis=0), atol=pos_tol, rtol=0, err_msg=where
                )
            np.testing.assert_allclose(obs, rec["obs"][n, t], atol=obs_tol, rtol=0, err_msg=where)
            assert not terminated and truncated == (t + 1 >= STEPS)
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
