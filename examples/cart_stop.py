"""A new env from scratch, with its hand-written controller, trained with temporal phasing through YAML.

    jaxphase train examples/cart_stop.yaml --out runs/cart-stop       # from the repository root

The task: a cart on a rail (a double integrator, dt 0.1) must come to rest on a target. obs = (position,
velocity, target); action = force in [-1, 1]; reward -|target - position| - 0.01 force^2 per step. The episode
score is the number of steps at rest on the target (|error| < 0.05 and |velocity| < 0.1); success is reaching
it once. The controller is a PD law, force = clip(kp error - kd velocity): with the default gains (kp 1,
kd 0.5) it overshoots and rings, so a policy can stop sooner than the rule it learned from.

This file imports nothing of jaxphase: only Brax's `Env` API and `envs.contract` (docs/extending.md).
"""

from __future__ import annotations

import contextlib
import io

import jax
import jax.numpy as jnp

with contextlib.redirect_stdout(io.StringIO()):  # brax imports mjx, which prints on import
    from brax.envs.base import Env, State

from envs.contract import Demonstrator, EpisodeMetrics

DT = 0.1


class CartStop(Env):
    """The env: Brax's API plus the contract (`episode_metrics`, `horizon`, `make_demonstrator`)."""

    episode_metrics = EpisodeMetrics(score={"at_rest": 1.0}, success="at_rest", headline="episode_score")

    def __init__(self, horizon: int = 64, kp: float = 1.0, kd: float = 0.5):
        self.horizon, self.kp, self.kd = horizon, kp, kd

    @property
    def observation_size(self) -> int:
        return 3

    @property
    def action_size(self) -> int:
        return 1

    @property
    def backend(self) -> str:
        return "jax"

    def reset(self, rng: jax.Array) -> State:
        k_x, k_target = jax.random.split(rng)
        x = jax.random.uniform(k_x, (), minval=-1.0, maxval=1.0)
        target = jax.random.uniform(k_target, (), minval=-0.5, maxval=0.5)
        physics = jnp.stack([x, 0.0, target])
        zero = jnp.zeros(())
        return State(physics, physics, zero, zero, {"at_rest": zero}, {"truncation": zero})

    def step(self, state: State, action: jax.Array) -> State:
        x, v, target = state.pipeline_state
        force = jnp.clip(action[0], -1.0, 1.0)
        v = v + DT * force
        x = jnp.clip(x + DT * v, -2.0, 2.0)
        error = target - x
        at_rest = ((jnp.abs(error) < 0.05) & (jnp.abs(v) < 0.1)).astype(jnp.float32)
        physics = jnp.stack([x, v, target])
        return state.replace(pipeline_state=physics, obs=physics, reward=-jnp.abs(error) - 0.01 * force ** 2,
                             metrics={"at_rest": at_rest})

    def controller(self, state: State) -> jax.Array:
        """The PD rule: the clean action in any state (the demonstrator's label)."""
        x, v, target = state.pipeline_state
        return jnp.clip(self.kp * (target - x) - self.kd * v, -1.0, 1.0)[None]

    def make_demonstrator(self, noise: float = 0.3, jitter: float = 0.1, per_step: bool = True,
                          label: str = "rule", q: str = "density") -> Demonstrator:
        """With probability `noise` a uniform force, else the rule's plus N(0, jitter^2); log q is that
        mixture's density. One action dim, so per-step and per-dim noise are the same; one label, one q."""
        del per_step, label, q
        jitter = max(jitter, 1e-3)  # a density needs some width

        def act(state: State, key: jax.Array):
            k_mask, k_uniform, k_jitter = jax.random.split(key, 3)
            rule = self.controller(state)
            noisy = rule + jitter * jax.random.normal(k_jitter, (1,))
            action = jnp.where(jax.random.uniform(k_mask) < noise,
                               jax.random.uniform(k_uniform, (1,), minval=-1.0, maxval=1.0), noisy)
            gauss = jnp.exp(-0.5 * ((action - rule) / jitter) ** 2) / (jitter * jnp.sqrt(2.0 * jnp.pi))
            inside = jnp.abs(action) <= 1.0
            return action, jnp.sum(jnp.log((1.0 - noise) * gauss + noise * 0.5 * inside))

        return Demonstrator(act=act, label=self.controller, settings={"noise": noise, "jitter": jitter})


def make_env(**kwargs) -> CartStop:
    """The entry point `env: {entry_point: examples/cart_stop.py:make_env, kp: 1.0}` names."""
    return CartStop(**kwargs)
