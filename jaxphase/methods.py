"""The method registry: `config.method` -> the `Algorithm` that `make_train` runs (ppo, temporal, reward, rnd)."""

from __future__ import annotations

from typing import Any, Callable

from jaxphase.algorithm import Algorithm
from jaxphase.config import TrainConfig
from jaxphase.distributions import ActionSpec
from jaxphase.ppo.algorithm import ppo_algorithm
from jaxphase.reward.algorithm import reward_algorithm
from jaxphase.rnd.algorithm import rnd_algorithm
from jaxphase.temporal.algorithm import temporal_algorithm

# The methods whose network has a second, intrinsic value head on the trunk (`ActorCritic.intrinsic_value`).
INTRINSIC_VALUE_METHODS = ("rnd",)


def make_algorithm(cfg: TrainConfig, raw_env: Any, policy_fn: Callable, spec: ActionSpec,
                   demonstrations: Any = None) -> Algorithm:
    """The method named in `cfg.method`; reward phasing needs its `demonstrations` (see make_train)."""
    if cfg.method == "ppo":
        return ppo_algorithm(cfg, policy_fn, spec)
    if cfg.method == "temporal":
        return temporal_algorithm(cfg, raw_env, policy_fn, spec)
    if cfg.method == "reward":
        return reward_algorithm(cfg, raw_env, policy_fn, spec, demonstrations)
    if cfg.method == "rnd":
        return rnd_algorithm(cfg, raw_env, policy_fn, spec)
    raise ValueError(f"method={cfg.method!r}: unknown")
