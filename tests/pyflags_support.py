"""Shared helpers for the PyFlags tests: JAX rollouts recorded step by step, and JAX draws for the reference."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from envs.pyflags import PyFlags, PyFlagsConfig
from envs.pyflags import dynamics

EVENT_NAMES = ("fired", "hit", "respawned", "picked_up", "dropped", "captured")


class JaxDrawSource:
    """The reference env's DrawSource, replaying exactly the draws the JAX simulator makes for `key`."""

    def __init__(self, key: jax.Array, config: PyFlagsConfig, steps: int):
        episode_key, heading_key = jax.random.split(key)
        self._headings = np.asarray(dynamics.reset_headings(heading_key), np.float64)
        draws = jax.vmap(lambda t: dynamics.step_draws(episode_key, t, config))(jnp.arange(steps))
        self._delay = np.asarray(draws.respawn_delay)
        self._heading = np.asarray(draws.respawn_heading, np.float64)

    def reset_headings(self) -> np.ndarray:
        return self._headings

    def step_draws(self, t: int) -> tuple[np.ndarray, np.ndarray]:
        return self._delay[t], self._heading[t]


@functools.lru_cache(maxsize=None)
def recorder(config: PyFlagsConfig, steps: int, blue: str):
    """A jitted function (keys (N,), actions (N, T, 3)) -> per-step records of N episodes.

    blue="actions" plays the given actions; blue="rules" lets the rule player drive blue.
    """
    env = PyFlags(config)

    def episode(key, actions):
        state = env.reset(key)

        def body(state, action):
            if blue == "rules":
                action = env.rule_action(state)
            state = env.step(state, action)
            g = state.pipeline_state
            record = {
                "pos": g.pos, "heading": g.heading, "alive": g.alive, "respawn_timer": g.respawn_timer,
                "reload": g.reload, "ghost": g.ghost, "flag_pos": g.flag_pos, "flag_carried": g.flag_carried,
                "bullet_pos": g.bullet_pos, "bullet_active": g.bullet_active, "obs": state.obs,
                "reward": state.reward, "action": action,
                **{f"event_{k}": getattr(g.events, k) for k in EVENT_NAMES},
            }
            return state, record

        return jax.lax.scan(body, state, actions)[1]

    return jax.jit(jax.vmap(episode))


def random_actions(rng: np.random.Generator, n: int, steps: int) -> np.ndarray:
    """Random blue actions spanning the action box (fire about half the time)."""
    a = np.empty((n, steps, 3), np.float32)
    a[..., 0] = rng.uniform(-1.0, 1.0, (n, steps))
    a[..., 1] = rng.uniform(0.0, 1.0, (n, steps))
    a[..., 2] = rng.uniform(0.0, 1.0, (n, steps))
    return a
