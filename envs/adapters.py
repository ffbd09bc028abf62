"""Other people's JAX envs as Brax-API envs with the `envs.contract` attributes jaxphase reads.

- `GymnaxEnv`: a gymnax env (`gymnax.make(id)`; the optional extra `pip install -e .[gymnax]`, gymnax 0.0.9,
  the one release that installs beside gymnasium 1.4 and runs on jax 0.10: docs/extending.md).
- `BraxTask`: one of Brax's own envs (`brax.envs.get_environment(name, **kwargs)`), which already speaks the
  API; the wrapper adds the horizon and the episode metrics (the score is the return).
- `WithHorizon`: any Brax-API env given the episode length it lacks.

Every adapter scores an episode by its return unless told otherwise (`EpisodeMetrics()`), and leaves the
time limit to Brax's `EpisodeWrapper`, as Brax's own envs do (`info["truncation"]` is the wrapper's).
This module imports nothing of jaxphase.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

with contextlib.redirect_stdout(io.StringIO()):  # brax imports mjx, which prints "Failed to import warp"
    from brax.envs.base import Env, State, Wrapper

from envs.contract import EpisodeMetrics

BRAX_HORIZON = 1000  # Brax's trainers' default episode_length


class WithHorizon(Wrapper):
    """`env` with a `horizon` (and, where it has none, `episode_metrics = EpisodeMetrics()`: score = return)."""

    def __init__(self, env: Env, horizon: int, episode_metrics: EpisodeMetrics | None = None):
        super().__init__(env)
        self.horizon = int(horizon)
        if episode_metrics is not None:
            self.episode_metrics = episode_metrics
        elif not isinstance(getattr(env, "episode_metrics", None), EpisodeMetrics):
            self.episode_metrics = EpisodeMetrics()


class BraxTask(WithHorizon):
    """`brax.envs.get_environment(name, **kwargs)` with a horizon (default Brax's 1000) and return as score.
    Actions are Brax's [-1, 1]^action_size."""

    def __init__(self, name: str, horizon: int | None = None, **kwargs: Any):
        with contextlib.redirect_stdout(io.StringIO()):
            from brax import envs as brax_envs

            if name not in brax_envs._envs:  # noqa: SLF001 (the registry Brax's get_environment reads)
                raise ValueError(f"env.brax={name!r}: not a Brax env; allowed values are {sorted(brax_envs._envs)}")
            env = brax_envs.get_environment(name, **kwargs)
        super().__init__(env, horizon or BRAX_HORIZON)
        self.name = name


class GymnaxEnv(Env):
    """A gymnax env as a Brax `Env`: the gymnax state and a key in `pipeline_state`, gymnax's `step_env`
    (no auto-reset; the rollout resets), `done` for a termination before gymnax's time limit, which is left to
    the `EpisodeWrapper` at `horizon` (= the env params' `max_steps_in_episode` by default). A termination on
    the time limit's own step reads as a time-out. Continuous actions: the Box's bounds; `Discrete(2)`: one
    binary action (0 or 1); other discrete spaces are refused."""

    def __init__(self, env_id: str, horizon: int | None = None, **params: Any):
        try:
            import gymnax
        except ImportError as err:
            raise ImportError(f"env.gymnax={env_id!r} needs gymnax: pip install -e '.[gymnax]' ({err})") from None
        try:
            self.env, default = gymnax.make(env_id)
        except Exception as err:  # gymnax raises ValueError for an unknown id
            raise ValueError(f"env.gymnax={env_id!r}: {str(err).splitlines()[0]} (gymnax ids: "
                             f"{', '.join(gymnax.registered_envs[:8])}, ...)") from None
        allowed = sorted(f.name for f in dataclasses.fields(default))
        unknown = sorted(set(params) - set(allowed))
        if unknown:
            raise ValueError(f"env.gymnax={env_id!r}: unknown env parameter {unknown[0]}; allowed: {', '.join(allowed)}")
        self.params = default.replace(**params) if params else default
        self.env_id = env_id
        self.horizon = int(horizon or self.params.max_steps_in_episode)
        self.episode_metrics = EpisodeMetrics()
        space = self.env.action_space(self.params)
        self.discrete = hasattr(space, "n")
        if self.discrete and int(space.n) != 2:
            raise ValueError(f"env.gymnax={env_id!r}: a Discrete({int(space.n)}) action space; jaxphase's policies "
                             f"act in continuous and binary dimensions (Discrete(2) only)")
        if self.discrete:
            self.action_low = np.zeros((0,), np.float32)
            self.action_high = np.zeros((0,), np.float32)
            self.binary_actions = 1
            self._action_size = 1
        else:
            shape = tuple(space.shape) or (1,)
            self.action_low = np.broadcast_to(np.asarray(space.low, np.float32), shape).reshape(-1).copy()
            self.action_high = np.broadcast_to(np.asarray(space.high, np.float32), shape).reshape(-1).copy()
            self.binary_actions = 0
            self._action_size = int(np.prod(shape))
            self._action_shape = tuple(space.shape)
        obs_shape = self.env.observation_space(self.params).shape
        self._observation_size = int(np.prod(obs_shape)) if obs_shape else 1

    @property
    def observation_size(self) -> int:
        return self._observation_size

    @property
    def action_size(self) -> int:
        return self._action_size

    @property
    def backend(self) -> str:
        return "jax"

    def _gymnax_action(self, action: jax.Array) -> jax.Array:
        if self.discrete:
            return (action[0] > 0.5).astype(jnp.int32)
        return jnp.clip(action, self.action_low, self.action_high).reshape(self._action_shape)

    def reset(self, rng: jax.Array) -> State:
        k_reset, k_next = jax.random.split(rng)
        obs, gstate = self.env.reset_env(k_reset, self.params)
        zero = jnp.zeros((), jnp.float32)
        return State((gstate, k_next), jnp.ravel(obs).astype(jnp.float32), zero, zero, {}, {"truncation": zero})

    def step(self, state: State, action: jax.Array) -> State:
        gstate, key = state.pipeline_state
        k_step, k_next = jax.random.split(key)
        obs, gstate, reward, done, _ = self.env.step_env(k_step, gstate, self._gymnax_action(action), self.params)
        # gymnax's done includes its own time limit: a termination is a done before it
        terminated = jnp.logical_and(done, gstate.time < self.params.max_steps_in_episode)
        return state.replace(pipeline_state=(gstate, k_next), obs=jnp.ravel(obs).astype(jnp.float32),
                             reward=jnp.asarray(reward, jnp.float32), done=terminated.astype(jnp.float32))
