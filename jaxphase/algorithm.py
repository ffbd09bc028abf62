"""What a method adds to the PPO loop: its behaviour in the rollout, its loss and its schedule.

`make_train` runs the same rollout / GAE / SGD loop for every method; an `Algorithm` supplies the parts
that differ. Plain PPO is the identity case (`ppo_algorithm`); temporal phasing is
`jaxphase.temporal.algorithm.temporal_algorithm`; reward phasing, `jaxphase.reward.algorithm.reward_algorithm`,
also uses the optional hooks (reward relabelling before GAE, a step after the SGD passes, the optimiser's
learning rate).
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
    init_schedule: Callable[[Any], Any]  # (key) -> schedule state of one seed (None for PPO)
    behaviour: Callable  # rollout act_fn(model, env_state, schedule, key) -> (..., schedule)
    loss: Callable  # (params, net, minibatch, schedule) -> (loss, metrics)
    update_schedule: Callable[[Any, dict], tuple[Any, dict]]  # (schedule, finished (T, N)) -> (schedule, metrics)
    data_keys: tuple[str, ...] = ()  # transition extras the loss reads besides obs/action/log_prob
    # Optional hooks (None: not used). model = (params, obs_stats); tr = the (T, N) transitions.
    # (schedule, tr, model, key, shared) -> (schedule, metrics), after the rollout and before relabel
    pre_relabel: Callable | None = None
    relabel: Callable | None = None  # (schedule, tr, model, key) -> (tr with new "reward", metrics), before GAE
    post_update: Callable | None = None  # (schedule, tr, model after SGD, key, shared) -> (schedule, metrics)
    hyperparameters: Callable | None = None  # schedule -> {"learning_rate": ...} for this iteration's SGD
    needs_next_obs: bool = False  # the rollout stores next_obs (before reset) and terminal
    # Arrays every seed reads and none changes (reward phasing's demonstrations): passed to the iteration
    # as one unbatched argument, so a vmap over seeds does not copy them per seed.
    shared: Any = None


def ppo_algorithm(cfg: TrainConfig, policy_fn: Callable, spec: ActionSpec) -> Algorithm:
    p = cfg.ppo

    def loss(params, net, mb, schedule):
        return ppo_loss(params, net, mb, p.clip_eps, p.vf_coef, p.ent_coef, p.normalize_advantage)

    return Algorithm(init_schedule=lambda key: None, behaviour=policy_behaviour(policy_fn, spec), loss=loss,
                     update_schedule=lambda schedule, finished: (schedule, {}))


def make_algorithm(cfg: TrainConfig, raw_env: Any, policy_fn: Callable, spec: ActionSpec,
                   demonstrations: Any = None) -> Algorithm:
    """The method named in `cfg.method`; reward phasing needs its `demonstrations` (see make_train)."""
    if cfg.method == "ppo":
        return ppo_algorithm(cfg, policy_fn, spec)
    if cfg.method == "temporal":
        from jaxphase.temporal.algorithm import temporal_algorithm

        return temporal_algorithm(cfg, raw_env, policy_fn, spec)
    if cfg.method == "reward":
        from jaxphase.reward.algorithm import reward_algorithm

        return reward_algorithm(cfg, raw_env, policy_fn, spec, demonstrations)
    raise ValueError(f"method={cfg.method!r}: unknown")



