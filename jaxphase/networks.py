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
    """(obs) -> (means (n_cont,), log_std (n_cont,), logits (n_bin,), value ())."""

    config: NetworkConfig
    n_continuous: int
    n_binary: int

    @nn.compact
    def __call__(self, obs: jax.Array):
        cfg = self.config
        if cfg.shared:
            actor = critic = MLP(cfg.hidden, cfg.activation, name="trunk")(obs)
        else:
            actor = MLP(cfg.hidden, cfg.activation, name="actor")(obs)
            critic = MLP(cfg.hidden, cfg.activation, name="critic")(obs)
        head = nn.Dense(self.n_continuous + self.n_binary, kernel_init=nn.initializers.orthogonal(0.01),
                        bias_init=nn.initializers.zeros, name="policy")(actor)
        value = nn.Dense(1, kernel_init=nn.initializers.orthogonal(1.0), bias_init=nn.initializers.zeros,
                         name="value")(critic)[..., 0]
        log_std = self.param("log_std", nn.initializers.constant(cfg.init_log_std), (self.n_continuous,))
        means, logits = head[..., : self.n_continuous], head[..., self.n_continuous:]
        return means, jnp.broadcast_to(log_std, means.shape), logits, value
