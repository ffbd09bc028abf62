"""The behaviour mixer: per env and step, does the RL policy or the demonstrator act?

Three variants (spec "Temporal phasing"): "step" (V1) draws Bernoulli(beta) every step; "block" (V2) draws
once per block of m steps of the episode and holds the draw; "prefix" (V3) gives the RL policy the first
round(beta x horizon) steps of every episode. beta = 0 never picks the policy, beta = 1 always does.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def rl_control(mixing: str, beta: jax.Array, steps: jax.Array, previous: jax.Array, key: jax.Array,
               block_steps: int, horizon: int) -> jax.Array:
    """Bool (N,): True where the RL policy acts this step.

    steps: (N,) steps already taken in each env's episode (Brax EpisodeWrapper's info["steps"]);
    previous: (N,) bool, last step's choice (what "block" holds between draws).
    """
    draw = jax.random.uniform(key, steps.shape) < beta
    if mixing == "step":
        return draw
    if mixing == "block":
        return jnp.where(steps.astype(jnp.int32) % block_steps == 0, draw, previous)
    if mixing == "prefix":
        return steps < jnp.round(beta * horizon)
    raise ValueError(f"temporal.mixing={mixing!r}: allowed step, block, prefix")
