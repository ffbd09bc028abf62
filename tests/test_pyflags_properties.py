"""Property tests: any action sequence (out of range, inf, NaN included) keeps the game well-formed."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from envs.pyflags import PyFlags, PyFlagsConfig

STEPS = 96
ENV = PyFlags(PyFlagsConfig(horizon=10_000, reload_steps=10, respawn_min=5, respawn_max=12))


@functools.lru_cache(maxsize=None)
def _rollout():
    def run(key, start_pos, carried, actions):
        state = ENV.reset(key)
        game = state.pipeline_state
        base = ENV.arena().base_centres
        flag_pos = jnp.where(carried[:, None], start_pos[::-1], base)
        state = state.replace(pipeline_state=game.replace(pos=start_pos, flag_pos=flag_pos, flag_carried=carried))

        def body(state, a):
            state = ENV.step(state, a)
            return state, (state.pipeline_state, state.reward, state.obs)

        return jax.lax.scan(body, state, actions)[1]

    return jax.jit(run)


floats = st.floats(width=32, allow_nan=True, allow_infinity=True)
actions = hnp.arrays(np.float32, (STEPS, 3), elements=st.one_of(floats, st.floats(-1.5, 1.5, width=32)))
positions = hnp.arrays(np.float32, (2, 2), elements=st.floats(25.0, 775.0, width=32))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), start_pos=positions, carried=st.tuples(st.booleans(), st.booleans()), acts=actions)
def test_state_stays_well_formed(seed, start_pos, carried, acts):
    games, rewards, obs = jax.device_get(
        _rollout()(jax.random.PRNGKey(seed), start_pos, np.array(carried), acts)
    )
    for leaf in jax.tree.leaves(games):
        if np.issubdtype(leaf.dtype, np.floating):
            assert np.isfinite(leaf).all()
    assert np.isfinite(obs).all() and np.abs(obs).max() <= 2.0  # the gymnasium Box bounds
    assert set(np.unique(rewards)) <= {-1.0, 0.0, 1.0}

    alive = games.alive
    pos = games.pos
    inside = (pos >= 25.0 - 1e-3) & (pos <= 775.0 + 1e-3)
    assert inside.all(axis=-1)[alive].all()
    lo = ENV.game_map.obstacle_centres - ENV.game_map.obstacle_half[:, None]
    hi = ENV.game_map.obstacle_centres + ENV.game_map.obstacle_half[:, None]
    for k in range(len(lo)):
        gap = np.maximum(np.maximum(lo[k] - pos, pos - hi[k]), 0.0)
        dist = np.hypot(gap[..., 0], gap[..., 1])
        assert (dist[alive] >= 25.0 - 1e-3).all()

    # Two live tanks overlap only while one of them is a ghost.
    solid = alive.all(axis=-1) & ~games.ghost.any(axis=-1)
    assert (np.linalg.norm(pos[:, 1] - pos[:, 0], axis=-1)[solid] >= 50.0 - 1e-3).all()

    # Each flag is in exactly one place: with a live carrier (at its position) or lying in the arena.
    for c in range(2):
        carried_c = games.flag_carried[:, c]
        carrier = 1 - c
        assert alive[carried_c, carrier].all()
        np.testing.assert_allclose(games.flag_pos[carried_c, c], pos[carried_c, carrier], atol=1e-4)
        assert ((games.flag_pos[:, c] >= 0.0) & (games.flag_pos[:, c] <= 800.0)).all()
    # Bullets in flight are inside the arena.
    active = games.bullet_active
    assert ((games.bullet_pos[active] >= -40.0) & (games.bullet_pos[active] <= 840.0)).all()
