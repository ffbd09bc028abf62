"""`config.method` -> the `Algorithm` that PPO's loop (`make_train`) runs: the method's record builds it
(`jaxphase.method_record`; ppo, temporal, reward, rnd and any on-policy method of your own)."""

from __future__ import annotations

from typing import Any, Callable

from jaxphase import method_record
from jaxphase.algorithm import Algorithm
from jaxphase.config import TrainConfig
from jaxphase.distributions import ActionSpec


def make_algorithm(cfg: TrainConfig, raw_env: Any, policy_fn: Callable, spec: ActionSpec,
                   demonstrations: Any = None, demonstrator: Any = None) -> Algorithm:
    """The method named in `cfg.method`; a method that trains against recorded demonstrations gets them (see
    make_train), one that shares control with the demonstrator gets `demonstrator` (None: the env's own)."""
    record = method_record.get(cfg.method)
    if record.trainer != "on_policy":
        raise ValueError(f"method={cfg.method!r} runs on the {record.trainer} trainer, not PPO's loop")
    algorithm = record.build(cfg, raw_env, policy_fn, spec, demonstrations, demonstrator)
    if not isinstance(algorithm, Algorithm):
        raise TypeError(f"method={cfg.method!r}: its record's build returned {type(algorithm).__name__}, "
                        f"expected jaxphase.algorithm.Algorithm")
    return algorithm
