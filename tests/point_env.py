"""A user's own env for the tests of issue 39: a point on a plane driven to a goal, with a hand-written
controller. Nothing here imports jaxphase; it uses only Brax's Env API and `envs.contract`.

obs = (position, goal) in [-1, 1]^4; action = velocity in [-1, 1]^2, the point moves by 0.1 x action; reward
-|goal - position| per step; the metric `at_goal` (within 0.1) is the success; `hits` counts the steps at the
goal (the episode score: EpisodeMetrics(score={"hits": 1.0})). The controller is a slow P-controller (gain 2,
noisy), so a policy can do better than it.
"""

from __future__ import annotations

import contextlib
import io

import jax
import jax.numpy as jnp

with contextlib.redirect_stdout(io.StringIO()):
    from brax.envs.base import Env, State

from envs.contract import Demonstrator, EpisodeMetrics

HORIZON = 32
GAIN = 2.0


class PointEnv(Env):
    episode_metrics = EpisodeMetrics(score={"hits": 1.0}, success="at_goal", headline="episode_score")

    def __init__(self, horizon: int = HORIZON, gain: float = GAIN):
        self.horizon = horizon
        self.gain = gain

    @property
    def observation_size(self) -> int:
        return 4

    @property
    def action_size(self) -> int:
        return 2

    @property
    def backend(self) -> str:
        return "jax"

    def reset(self, rng: jax.Array) -> State:
        k_pos, k_goal = jax.random.split(rng)
        pos = jax.random.uniform(k_pos, (2,), minval=-1.0, maxval=1.0)
        goal = jax.random.uniform(k_goal, (2,), minval=-0.5, maxval=0.5)
        zero = jnp.zeros(())
        return State((pos, goal), jnp.concatenate([pos, goal]), zero, zero, {"hits": zero, "at_goal": zero},
                     {"truncation": zero})

    def step(self, state: State, action: jax.Array) -> State:
        pos, goal = state.pipeline_state
        pos = jnp.clip(pos + 0.1 * jnp.clip(action, -1.0, 1.0), -1.0, 1.0)
        dist = jnp.linalg.norm(goal - pos)
        at_goal = (dist < 0.1).astype(jnp.float32)
        return state.replace(pipeline_state=(pos, goal), obs=jnp.concatenate([pos, goal]), reward=-dist,
                             metrics={**state.metrics, "hits": at_goal, "at_goal": at_goal})

    def controller(self, state: State) -> jax.Array:
        pos, goal = state.pipeline_state
        return jnp.clip(self.gain * (goal - pos), -1.0, 1.0)

    def make_demonstrator(self, noise: float = 0.2, jitter: float = 0.0, per_step: bool = False,
                          label: str = "rule", q: str = "density") -> Demonstrator:
        """The controller with each dimension replaced by U(-1, 1) with probability `noise`."""
        del jitter, per_step, label, q  # one kind of noise and one label only

        def act(state: State, key: jax.Array):
            k_mask, k_value = jax.random.split(key)
            clean = self.controller(state)
            replace = jax.random.uniform(k_mask, (2,)) < noise
            action = jnp.where(replace, jax.random.uniform(k_value, (2,), minval=-1.0, maxval=1.0), clean)
            per_dim = jnp.where(replace, jnp.log(noise / 2.0), jnp.log1p(-noise))
            return action, jnp.sum(per_dim)

        return Demonstrator(act=act, label=self.controller, settings={"noise": noise})


def make_env(**kwargs) -> PointEnv:
    """The entry point `env: {entry_point: "point_env:make_env", gain: 2.0}` names."""
    return PointEnv(**kwargs)


def make_env_without_contract(**kwargs):
    """An env that forgot `episode_metrics` (what the one-line error is for)."""
    env = PointEnv(**kwargs)
    env.episode_metrics = None
    return env
