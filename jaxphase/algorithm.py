"""What a method adds to the PPO loop: its behaviour in the rollout, its loss and its schedule.

`make_train` runs the same rollout / GAE / SGD loop for every method; an `Algorithm` supplies the parts
that differ. Plain PPO is the identity case (`jaxphase.ppo.algorithm.ppo_algorithm`); temporal phasing is
`jaxphase.temporal.algorithm.temporal_algorithm`; reward phasing, `jaxphase.reward.algorithm.reward_algorithm`,
also uses the optional hooks (reward relabelling before GAE, a step after the SGD passes, the optimiser's
learning rate); RND, `jaxphase.rnd.algorithm.rnd_algorithm`, replaces the GAE (two of them, over two value
heads) and trains its predictor after the SGD passes. This module holds only the type; each method's record (`jaxphase.method_record`) builds its Algorithm,
so the methods import this module and nothing here imports them.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable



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
    # (schedule, tr, values (T, N, heads), last_values (N, heads)) -> (schedule, {"advantage": (T, N), "target":
    # (T, N, ...)}, metrics): the advantages and value targets in place of the one GAE over `value`; the values
    # are every value head of the critic (`ActorCritic.values`) on tr["obs"] and on the observation after the
    # rollout (RND: an extrinsic and an intrinsic GAE)
    advantages: Callable | None = None
    post_update: Callable | None = None  # (schedule, tr, model after SGD, key, shared) -> (schedule, metrics)
    hyperparameters: Callable | None = None  # schedule -> {"learning_rate": ...} for this iteration's SGD
    needs_next_obs: bool = False  # the rollout stores next_obs (before reset) and terminal
    # Arrays every seed reads and none changes (reward phasing's demonstrations): passed to the iteration
    # as one unbatched argument, so a vmap over seeds does not copy them per seed.
    shared: Any = None
