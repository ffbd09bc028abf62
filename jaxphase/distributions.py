"""The policy's action distribution: independent Gaussians for continuous dims, Bernoullis for binary ones.

A Gaussian sample u is stored as drawn (its log-prob is exact); the env action is
centre + half_width * u, and the env clips it to its bounds (PyFlags does, by its rules), so the bounds
are respected without a squashing Jacobian. A binary dim is sent to the env as 0.0 or 1.0.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

LOG_2PI = float(np.log(2.0 * np.pi))


@dataclasses.dataclass(frozen=True)
class ActionSpec:
    """Layout of an env action: continuous dims first (with bounds), then binary dims."""

    low: tuple[float, ...]
    high: tuple[float, ...]
    n_binary: int

    @property
    def n_continuous(self) -> int:
        return len(self.low)

    @property
    def size(self) -> int:
        return self.n_continuous + self.n_binary


PYFLAGS_ACTIONS = ActionSpec(low=(-1.0, 0.0), high=(1.0, 1.0), n_binary=1)
FETCH_ACTIONS = ActionSpec(low=(-1.0,) * 4, high=(1.0,) * 4, n_binary=0)
UNIT3_ACTIONS = ActionSpec(low=(-1.0,) * 3, high=(1.0,) * 3, n_binary=0)  # PyFlags with env.action_space="unit"


def sample(key: jax.Array, means, log_std, logits) -> jax.Array:
    """Draw a stored action: (..., n_cont + n_bin) = Gaussian u, then binary 0/1."""
    k_u, k_b = jax.random.split(key)
    u = means + jnp.exp(log_std) * jax.random.normal(k_u, means.shape, means.dtype)
    b = jax.random.bernoulli(k_b, jax.nn.sigmoid(logits)).astype(means.dtype)
    return jnp.concatenate([u, b], axis=-1)


def mode(means, log_std, logits) -> jax.Array:
    """The most likely stored action (deterministic evaluation)."""
    return jnp.concatenate([means, (logits > 0).astype(means.dtype)], axis=-1)


def log_prob(action: jax.Array, means, log_std, logits) -> jax.Array:
    n = means.shape[-1]
    u, b = action[..., :n], action[..., n:]
    z = (u - means) * jnp.exp(-log_std)
    gauss = -0.5 * jnp.sum(z * z + 2.0 * log_std + LOG_2PI, axis=-1)
    # log sigmoid(l) for b = 1, log sigmoid(-l) for b = 0
    bern = jnp.sum(-jax.nn.softplus(jnp.where(b > 0.5, -logits, logits)), axis=-1)
    return gauss + bern


def entropy(means, log_std, logits) -> jax.Array:
    gauss = jnp.sum(log_std + 0.5 * (1.0 + LOG_2PI), axis=-1)
    p = jax.nn.sigmoid(logits)
    bern = jnp.sum(jax.nn.softplus(logits) - p * logits, axis=-1)
    return gauss + bern


def to_env(action: jax.Array, spec: ActionSpec) -> jax.Array:
    """Stored action -> env action (continuous rescaled around the box centre; binary as is)."""
    low, high = jnp.asarray(spec.low, action.dtype), jnp.asarray(spec.high, action.dtype)
    n = spec.n_continuous
    cont = 0.5 * (low + high) + 0.5 * (high - low) * action[..., :n]
    return jnp.concatenate([cont, action[..., n:]], axis=-1)


def from_env(env_action: jax.Array, spec: ActionSpec) -> jax.Array:
    """Env action -> stored action (inverse of `to_env`; binary read as value >= 0.5)."""
    low, high = jnp.asarray(spec.low, env_action.dtype), jnp.asarray(spec.high, env_action.dtype)
    n = spec.n_continuous
    u = (env_action[..., :n] - 0.5 * (low + high)) / (0.5 * (high - low))
    return jnp.concatenate([u, (env_action[..., n:] >= 0.5).astype(env_action.dtype)], axis=-1)
