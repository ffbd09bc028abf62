"""RND's two networks, one architecture: the fixed random target and the predictor trained to match it
(appendix A.2: 2 hidden layers of 32 tanh nodes and 16 output features, in every domain)."""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import numpy as np

from jaxphase.networks import MLP


class FeatureNet(nn.Module):
    """(obs) -> (features,): an MLP, then a linear feature layer (orthogonal init, as the actor-critic)."""

    hidden: Sequence[int]
    activation: str
    features: int

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:
        x = MLP(self.hidden, self.activation)(obs)
        return nn.Dense(self.features, kernel_init=nn.initializers.orthogonal(np.sqrt(2.0)),
                        bias_init=nn.initializers.zeros)(x)
