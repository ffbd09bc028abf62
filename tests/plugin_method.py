"""A method of a user's own, outside the package (issue 39): PPO on the sign of the env's reward. Importing
this module registers it; a config names it with `plugins: [plugin_method]` and `method: ppo_sign`."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp

from jaxphase.method_record import MethodRecord, register
from jaxphase.ppo.algorithm import ppo_algorithm


def build(cfg, raw_env, policy_fn, spec, demonstrations=None, demonstrator=None):
    def relabel(schedule, tr, model, key):
        r = tr["reward"]
        sign = jnp.sign(r)
        return {**tr, "reward": sign}, {"sign_reward_mean": sign.mean(), "positive_share": jnp.mean(r > 0),
                                        "negative_share": jnp.mean(r < 0)}

    return dataclasses.replace(ppo_algorithm(cfg, policy_fn, spec), relabel=relabel)


RECORD = register(MethodRecord(name="ppo_sign", build=build, log_metrics=("sign_reward_mean", "positive_share", "negative_share")))
