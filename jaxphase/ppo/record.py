"""PPO's method record: the plain policy-gradient loop, nothing added."""

from __future__ import annotations

from jaxphase.method_record import MethodRecord, register


def build(cfg, raw_env, policy_fn, spec, demonstrations=None, demonstrator=None):
    from jaxphase.ppo.algorithm import ppo_algorithm

    return ppo_algorithm(cfg, policy_fn, spec)


RECORD = register(MethodRecord(name="ppo", display="PPO", build=build))
