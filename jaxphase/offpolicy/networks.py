"""The deterministic actor (tanh to [-1, 1]) and a stack of Q critics (one for DDPG, two for TD3)."""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp

from jaxphase.networks import ACTIVATION


class _Tower(nn.Module):
    widths: Sequence[int]
    activation: str
    out: int

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for w in self.widths:
            x = ACTIVATION[self.activation](nn.Dense(w)(x))
        return nn.Dense(self.out)(x)


class Actor(nn.Module):
    """obs -> action in [-1, 1]^action_size."""

    hidden: Sequence[int]
    activation: str
    action_size: int

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:
        return jnp.tanh(_Tower(self.hidden, self.activation, self.action_size)(obs))


class Critics(nn.Module):
    """(obs, action) -> (n_critics, ...) Q values, each critic its own network."""

    hidden: Sequence[int]
    activation: str
    n_critics: int = 1

    @nn.compact
    def __call__(self, obs: jax.Array, action: jax.Array) -> jax.Array:
        x = jnp.concatenate([obs, action], axis=-1)
        return jnp.stack([_Tower(self.hidden, self.activation, 1, name=f"q{i}")(x)[..., 0]
                          for i in range(self.n_critics)])
