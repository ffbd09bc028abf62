"""Running mean/variance of observations (parallel Welford merge), applied at the network input.

Without it PPO does not learn pyflags-reach (measured: neither ours nor Brax's PPO with
normalize_observations=False moved off a return of about 0.1-4 in 1.3M steps; with it both solve the task).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class RunningStats:
    mean: jax.Array
    m2: jax.Array  # sum of squared deviations
    count: jax.Array

    @classmethod
    def create(cls, size: int) -> "RunningStats":
        return cls(jnp.zeros((size,)), jnp.zeros((size,)), jnp.zeros(()))

    def update(self, batch: jax.Array) -> "RunningStats":
        """Merge a batch (..., size) into the statistics."""
        x = batch.reshape(-1, batch.shape[-1])
        n = x.shape[0]
        b_mean = x.mean(axis=0)
        b_m2 = ((x - b_mean) ** 2).sum(axis=0)
        total = self.count + n
        delta = b_mean - self.mean
        mean = self.mean + delta * n / total
        m2 = self.m2 + b_m2 + delta**2 * self.count * n / total
        return RunningStats(mean, m2, total)

    def normalize(self, obs: jax.Array, clip: float = 5.0) -> jax.Array:
        var = jnp.where(self.count > 1, self.m2 / jnp.maximum(self.count - 1, 1.0), 1.0)
        return jnp.clip((obs - self.mean) / jnp.sqrt(var + 1e-6), -clip, clip)
