"""RND's method record: PPO with a random-network-distillation bonus and a second value head."""

from __future__ import annotations

from jaxphase.method_record import MethodRecord, register


def build(cfg, raw_env, policy_fn, spec, demonstrations=None, demonstrator=None):
    from jaxphase.rnd.algorithm import rnd_algorithm

    return rnd_algorithm(cfg, raw_env, policy_fn, spec)


RECORD = register(MethodRecord(
    name="rnd", display="RND", build=build, section="rnd", intrinsic_value=True,
    sweepable=("rnd.learning_rate", "rnd.update_proportion", "rnd.ext_coef", "rnd.int_coef", "rnd.gamma_int",
               "rnd.obs_clip")))
