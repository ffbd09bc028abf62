"""Actor-critic MLPs from `NetworkConfig`: orthogonal init, tanh/relu, shared trunk or separate towers.

The policy head outputs the parameters of the action distribution (`jaxphase.distributions`): Gaussian
means for the continuous dimensions (a state-independent log-std parameter) and Bernoulli logits for the
binary ones.

Every layer also runs features-major: `ActorCritic.features_major(obs_t)` takes the observations as (features,
batch) and computes each layer as kernel^T @ x, with the same parameters: the same arithmetic, rounded apart in
the last digits. `ppo.minibatch_layout=features_major` gives it the SGD's minibatches: on XLA:CPU the dense layers
alone run faster so, the whole SGD not (benchmarks/pilots/minibatch_layout.py, docs/benchmarks.md).
"""

from __future__ import annotations

from typing import Callable, Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from jaxphase.config import NetworkConfig

ACTIVATION = {"tanh": nn.tanh, "relu": nn.relu}


class Dense(nn.Module):
    """`flax.linen.Dense`'s layer (the same parameter names, shapes and initialisation, so the same parameters
    for a key), which can also take features-major input: x of (in, batch) -> (out, batch)."""

    features: int
    kernel_init: Callable = nn.initializers.lecun_normal()
    bias_init: Callable = nn.initializers.zeros

    @nn.compact
    def __call__(self, x: jax.Array, features_major: bool = False) -> jax.Array:
        fan_in = x.shape[0] if features_major else x.shape[-1]
        kernel = self.param("kernel", self.kernel_init, (fan_in, self.features), jnp.float32)
        bias = self.param("bias", self.bias_init, (self.features,), jnp.float32)
        if features_major:
            return jnp.tensordot(kernel, x, axes=(0, 0)) + bias.reshape((-1,) + (1,) * (x.ndim - 1))
        return jax.lax.dot_general(x, kernel, (((x.ndim - 1,), (0,)), ((), ()))) + bias


class MLP(nn.Module):
    widths: Sequence[int]
    activation: str

    @nn.compact
    def __call__(self, x: jax.Array, features_major: bool = False) -> jax.Array:
        for w in self.widths:
            x = Dense(w, kernel_init=nn.initializers.orthogonal(np.sqrt(2.0)), bias_init=nn.initializers.zeros)(
                x, features_major)
            x = ACTIVATION[self.activation](x)
        return x


class ActorCritic(nn.Module):
    """(obs) -> (means (n_cont,), log_std (n_cont,), logits (n_bin,), value ()).

    `policy` and `value` compute one side alone, so a rollout can run the actor per step and the critic
    once over the whole rollout in one large batch (as Brax's PPO does).

    `intrinsic_value` (RND) adds a second value head, of the intrinsic return, on the same trunk (or critic
    tower): then the value of `__call__` is (2,), (extrinsic, intrinsic), `value` stays the extrinsic head
    and `values` gives both. Without it the parameters are exactly those of the one-head network.
    """

    config: NetworkConfig
    n_continuous: int
    n_binary: int
    intrinsic_value: bool = False

    def setup(self) -> None:
        cfg = self.config
        if cfg.shared:
            self.trunk = MLP(cfg.hidden, cfg.activation)
        else:
            self.actor = MLP(cfg.hidden, cfg.activation)
            self.critic = MLP(cfg.hidden, cfg.activation)
        self.policy_head = Dense(self.n_continuous + self.n_binary, kernel_init=nn.initializers.orthogonal(0.01),
                                 bias_init=nn.initializers.zeros)
        self.value_head = Dense(1, kernel_init=nn.initializers.orthogonal(1.0), bias_init=nn.initializers.zeros)
        if self.intrinsic_value:
            self.int_value_head = Dense(1, kernel_init=nn.initializers.orthogonal(1.0),
                                        bias_init=nn.initializers.zeros)
        self.log_std = self.param("log_std", nn.initializers.constant(cfg.init_log_std), (self.n_continuous,))

    def _heads_policy(self, features: jax.Array):
        head = self.policy_head(features)
        means, logits = head[..., : self.n_continuous], head[..., self.n_continuous:]
        return means, jnp.broadcast_to(self.log_std, means.shape), logits

    def policy(self, obs: jax.Array):
        return self._heads_policy(self.trunk(obs) if self.config.shared else self.actor(obs))

    def value(self, obs: jax.Array) -> jax.Array:
        return self.value_head(self.trunk(obs) if self.config.shared else self.critic(obs))[..., 0]

    def _heads_values(self, features: jax.Array) -> jax.Array:
        """Every value head: (..., 1), or (..., 2) = (extrinsic, intrinsic) with `intrinsic_value`."""
        if self.intrinsic_value:
            return jnp.concatenate([self.value_head(features), self.int_value_head(features)], axis=-1)
        return self.value_head(features)

    def values(self, obs: jax.Array) -> jax.Array:
        return self._heads_values(self.trunk(obs) if self.config.shared else self.critic(obs))

    def __call__(self, obs: jax.Array):
        if self.intrinsic_value:
            if self.config.shared:
                features = self.trunk(obs)
                return (*self._heads_policy(features), self._heads_values(features))
            return (*self.policy(obs), self.values(obs))
        if self.config.shared:
            features = self.trunk(obs)
            return (*self._heads_policy(features), self.value_head(features)[..., 0])
        return (*self.policy(obs), self.value(obs))

    def features_major(self, obs_t: jax.Array):
        """`__call__` on observations given features-major, obs_t of (obs_size, batch); the outputs are
        batch-major as `__call__`'s: (batch, n_cont), (batch, n_cont), (batch, n_bin), (batch,) or (batch, 2)."""
        cfg = self.config
        if cfg.shared:
            f_policy = f_value = self.trunk(obs_t, True)
        else:
            f_policy, f_value = self.actor(obs_t, True), self.critic(obs_t, True)
        head = self.policy_head(f_policy, True).T
        means, logits = head[:, : self.n_continuous], head[:, self.n_continuous:]
        if self.intrinsic_value:
            value = jnp.concatenate([self.value_head(f_value, True), self.int_value_head(f_value, True)], axis=0).T
        else:
            value = self.value_head(f_value, True)[0]
        return means, jnp.broadcast_to(self.log_std, means.shape), logits, value
