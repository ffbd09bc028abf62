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

    def normalize(self, obs: jax.Array, clip: float = 5.0, features_major: bool = False) -> jax.Array:
        """(obs - mean) / std, clipped; obs (..., size), or (size, ...) with `features_major`."""
        var = jnp.where(self.count > 1, self.m2 / jnp.maximum(self.count - 1, 1.0), 1.0)
        mean, std = self.mean, jnp.sqrt(var + 1e-6)
        if features_major:
            mean, std = (a.reshape(a.shape + (1,) * (obs.ndim - 1)) for a in (mean, std))
        return jnp.clip((obs - mean) / std, -clip, clip)
