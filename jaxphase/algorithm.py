"""What a method adds to the PPO loop: its behaviour in the rollout, its loss and its schedule.

`make_train` runs the same rollout / GAE / SGD loop for every method; an `Algorithm` supplies the parts
that differ. Plain PPO is the identity case (`ppo_algorithm`); temporal phasing is
`jaxphase.temporal.algorithm.temporal_algorithm`.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from jaxphase.config import TrainConfig
from jaxphase.distributions import ActionSpec
from jaxphase.ppo.losses import ppo_loss
from jaxphase.ppo.rollout import policy_behaviour


@dataclasses.dataclass(frozen=True)
class Algorithm:
    init_schedule: Callable[[], Any]  # () -> schedule state of one seed (None for PPO)
    behaviour: Callable  # rollout act_fn(model, env_state, schedule, key) -> (..., schedule)
    loss: Callable  # (params, net, minibatch, schedule) -> (loss, metrics)
    update_schedule: Callable[[Any, dict], tuple[Any, dict]]  # (schedule, finished (T, N)) -> (schedule, metrics)
    data_keys: tuple[str, ...] = ()  # transition extras the loss reads besides obs/action/log_prob


def ppo_algorithm(cfg: TrainConfig, policy_fn: Callable, spec: ActionSpec) -> Algorithm:
    p = cfg.ppo

    def loss(params, net, mb, schedule):
        return ppo_loss(params, net, mb, p.clip_eps, p.vf_coef, p.ent_coef, p.normalize_advantage)

    return Algorithm(init_schedule=lambda: None, behaviour=policy_behaviour(policy_fn, spec), loss=loss,
                     update_schedule=lambda schedule, finished: (schedule, {}))


def make_algorithm(cfg: TrainConfig, raw_env: Any, policy_fn: Callable, spec: ActionSpec) -> Algorithm:
    if cfg.method == "ppo":
        return ppo_algorithm(cfg, policy_fn, spec)
    if cfg.method == "temporal":
        from jaxphase.temporal.algorithm import temporal_algorithm

        return temporal_algorithm(cfg, raw_env, policy_fn, spec)
    raise ValueError(f"method={cfg.method!r}: unknown")



