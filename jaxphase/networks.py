"""Actor-critic MLPs from `NetworkConfig`: orthogonal init, tanh/relu, shared trunk or separate towers.

The policy head outputs the parameters of the action distribution (`jaxphase.distributions`): Gaussian
means for the continuous dimensions (a state-independent log-std parameter) and Bernoulli logits for the
binary ones.
"""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from jaxphase.config import NetworkConfig

ACTIVATION = {"tanh": nn.tanh, "relu": nn.relu}


class MLP(nn.Module):
    widths: Sequence[int]
    activation: str

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for w in self.widths:
            x = nn.Dense(w, kernel_init=nn.initializers.orthogonal(np.sqrt(2.0)), bias_init=nn.initializers.zeros)(x)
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
        self.policy_head = nn.Dense(self.n_continuous + self.n_binary, kernel_init=nn.initializers.orthogonal(0.01),
                                    bias_init=nn.initializers.zeros)
        self.value_head = nn.Dense(1, kernel_init=nn.initializers.orthogonal(1.0), bias_init=nn.initializers.zeros)
        if self.intrinsic_value:
            self.int_value_head = nn.Dense(1, kernel_init=nn.initializers.orthogonal(1.0),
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
