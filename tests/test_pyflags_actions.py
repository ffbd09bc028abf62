"""PyFlags action conventions: the appendix's (default) and Brax's [-1, 1]^3 ("unit") play the same game."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from envs.pyflags import PyFlags, PyFlagsConfig, PyFlagsReach
from envs.pyflags.dynamics import unit_to_appendix
from envs.pyflags.reference import ReferencePyFlags, sanitize_action

STEPS = 150
EPISODES = 4
# Short reload and respawn times, tanks starting 200 px apart: shots, hits and respawns within the rollout.
GAME = dict(horizon=10_000, reload_steps=10, respawn_min=5, respawn_max=12)
START = np.array([[200.0, 400.0], [400.0, 400.0]], np.float32)


@functools.lru_cache(maxsize=None)
def _rollout(env_class: type, action_space: str):
    env = env_class(PyFlagsConfig(**GAME, action_space=action_space))

    def episode(key, actions):
        state = env.reset(key)
        state = state.replace(pipeline_state=state.pipeline_state.replace(pos=jnp.asarray(START)))

        def body(state, action):
            state = env.step(state, action)
            return state, (state.pipeline_state, state.obs, state.reward, state.done, state.metrics)

        return jax.lax.scan(body, state, actions)[1]

    return jax.jit(jax.vmap(episode))


def unit_actions(rng: np.random.Generator) -> np.ndarray:
    """Uniform actions in [-1, 1]^3 with the edges mixed in: -1, 1, 0, -0 and a tiny negative fire value."""
    a = rng.uniform(-1.0, 1.0, (EPISODES, STEPS, 3)).astype(np.float32)
    edges = np.array([-1.0, 1.0, 0.0, -0.0, -1e-8], np.float32)
    mask = rng.random(a.shape) < 0.1
    a[mask] = rng.choice(edges, mask.sum())
    return a


def mapped_by_hand(a: np.ndarray) -> np.ndarray:
    """The unit -> appendix mapping, written out in NumPy float32."""
    linear = (a[..., 1] + np.float32(1.0)) / np.float32(2.0)
    fire = (a[..., 2] >= 0.0).astype(np.float32)
    return np.stack([a[..., 0], linear, fire], axis=-1)


# full_opt: two programs (the mapping inside the env, or by hand before it) equal bit for bit as users compile them;
# at the suite's LLVM -O0 24 of 81,600 floats differ in the last digit (conftest.py)
@pytest.mark.full_opt
@pytest.mark.parametrize("env_class", [PyFlags, PyFlagsReach])
def test_unit_actions_play_the_appendix_game_bit_for_bit(env_class):
    keys = jax.random.split(jax.random.PRNGKey(5), EPISODES)
    a_unit = unit_actions(np.random.default_rng(0))
    unit = jax.device_get(_rollout(env_class, "unit")(keys, a_unit))
    appendix = jax.device_get(_rollout(env_class, "appendix")(keys, mapped_by_hand(a_unit)))
    jax.tree.map(np.testing.assert_array_equal, unit, appendix)
    game = unit[0]
    assert game.events.fired[..., 0].sum() > 10  # blue's fire bit went through the mapping
    if env_class is PyFlags:
        assert game.events.hit.sum() > 2 and game.events.respawned.sum() > 0


@pytest.mark.parametrize("env_class", [PyFlags, PyFlagsReach])
@pytest.mark.parametrize(
    "action_space,low,high", [("appendix", [-1, 0, 0], [1, 1, 1]), ("unit", [-1, -1, -1], [1, 1, 1])]
)
def test_action_bounds_follow_the_option(env_class, action_space, low, high):
    env = env_class(PyFlagsConfig(action_space=action_space))
    for bound, want in ((env.action_low, low), (env.action_high, high)):
        assert bound.dtype == np.float32 and bound.shape == (3,)
        np.testing.assert_array_equal(bound, want)
    space = ReferencePyFlags(PyFlagsConfig(action_space=action_space)).action_space
    np.testing.assert_array_equal(space.low, low)
    np.testing.assert_array_equal(space.high, high)


def test_default_is_the_appendix_convention():
    assert PyFlagsConfig().action_space == "appendix"


@pytest.mark.parametrize("value", ["brax", "Unit", "", None, 1])
def test_bad_action_space_names_the_field_and_the_choices(value):
    with pytest.raises(ValueError, match=r"PyFlagsConfig\.action_space=.* is invalid: allowed 'appendix' or 'unit'"):
        PyFlagsConfig(action_space=value)


def test_unit_mapping_sanitises_in_its_own_box():
    raw = np.array(
        [[np.nan, np.nan, np.nan], [2.0, 3.0, -5.0], [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], [0.25, 0.0, -1e-8]],
        np.float32,
    )
    want = np.array([[0.0, 0.5, 1.0], [1.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 1.0, 1.0], [0.25, 0.5, 0.0]])
    np.testing.assert_array_equal(np.asarray(jax.jit(unit_to_appendix)(raw)), want)
    for a, w in zip(raw, want):  # the reference env reads a unit action the same way
        assert sanitize_action(a, "unit") == (w[0], w[1], bool(w[2] >= 0.5))


def test_ppo_trains_in_the_unit_action_space():
    """`env.action_space: unit` gives the trainer Brax's [-1, 1]^3 Gaussian (no Bernoulli fire dim), and the
    env reads it in that convention (a few iterations; the loss and the parameters stay finite)."""
    import jax
    import numpy as np

    from jaxphase.config import config_from_dict
    from jaxphase.distributions import UNIT3_ACTIONS
    from jaxphase.onpolicy.train import make_train

    cfg = config_from_dict({"env": {"name": "pyflags-reach", "horizon": 16, "action_space": "unit"},
                            "network": {"hidden": [8], "shared": False},
                            "ppo": {"total_steps": 2 * 4 * 8, "num_envs": 4, "unroll_length": 8, "num_minibatches": 1,
                                    "update_epochs": 1},
                            "run": {"chunk_iterations": 2}})
    trainer = make_train(cfg)
    assert trainer.action_spec == UNIT3_ACTIONS
    np.testing.assert_array_equal(trainer.env.action_low, -np.ones(3, np.float32))
    state, metrics = jax.jit(trainer.chunk)(jax.jit(trainer.init)(jax.random.PRNGKey(0)))
    assert np.isfinite(np.asarray(metrics["loss"])).all()
    assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(state.params))
