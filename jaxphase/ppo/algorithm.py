"""Plain PPO as an `Algorithm`: the identity case of the shared loop (no schedule, the clipped PPO loss)."""

from __future__ import annotations

from typing import Callable

from jaxphase.algorithm import Algorithm
from jaxphase.config import TrainConfig
from jaxphase.distributions import ActionSpec
from jaxphase.ppo.losses import ppo_loss
from jaxphase.ppo.rollout import policy_behaviour


def ppo_algorithm(cfg: TrainConfig, policy_fn: Callable, spec: ActionSpec) -> Algorithm:
    p = cfg.ppo

    def loss(params, net, mb, schedule):
        return ppo_loss(params, net, mb, p.clip_eps, p.vf_coef, p.ent_coef, p.normalize_advantage)

    return Algorithm(init_schedule=lambda key: None, behaviour=policy_behaviour(policy_fn, spec), loss=loss,
                     update_schedule=lambda schedule, finished: (schedule, {}))
