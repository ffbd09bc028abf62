"""Temporal phasing as an `Algorithm` of the PPO loop: mixed behaviour, IS loss, phase schedule.

The schedule state (beta's advances, the score window, w_r) and the mixer's per-env choice live in
`TrainState.schedule`, so a vmap over seeds gives every seed its own beta.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from envs.contract import Demonstrator, EpisodeMetrics, demonstrator_of, episode_metrics_of
from jaxphase import distributions
from jaxphase.algorithm import Algorithm
from jaxphase.config import LOG_Z_SIGN, ConfigError, TrainConfig
from jaxphase.distributions import ActionSpec
from jaxphase.temporal import schedule as phase
from jaxphase.temporal.losses import temporal_loss
from jaxphase.temporal.mixing import rl_control


@struct.dataclass
class TemporalState:
    phase: phase.PhaseState
    control: jax.Array  # (num_envs,) bool: the RL policy acted at the last step
    # () int32 iterations ended at beta = 1 (temporal.imitation_decay "after_beta_1" only: None otherwise, so
    # the state, and the checkpoints of runs without the decay, keep their structure)
    full_iterations: jax.Array | None = None


def imitation_scale(full_iterations: jax.Array | None, t) -> jax.Array | float:
    """The factor on imitation_coef: 1, or with `imitation_decay: after_beta_1` linear from 1 to
    imitation_decay_floor over the first imitation_decay_iterations iterations at beta = 1."""
    if t.imitation_decay == "none" or full_iterations is None:
        return 1.0
    progress = full_iterations.astype(jnp.float32) / t.imitation_decay_iterations
    return jnp.maximum(t.imitation_decay_floor, 1.0 - progress * (1.0 - t.imitation_decay_floor))


def log_half_width(spec: ActionSpec) -> float:
    """sum_d log(half width) of the continuous dims: the policy's density lives in the stored (unit) space,
    so a demonstrator step stores log q_env + this, and exp(log pi - stored) = pi_env / q_env."""
    return float(np.sum(np.log(0.5 * (np.asarray(spec.high) - np.asarray(spec.low)))))


def temporal_demonstrator(cfg: TrainConfig, raw_env: Any) -> Demonstrator:
    """The env's demonstrator with the `temporal:` block's noise settings; its label is the imitation target
    (`bc_target` rule_intent asks for that label, rule and taken for the clean rule)."""
    t = cfg.temporal
    try:
        return demonstrator_of(raw_env, noise=t.demo_noise, jitter=t.demo_jitter,
                               per_step=t.demo_noise_mode == "per_step",
                               label="rule_intent" if t.bc_target == "rule_intent" else "rule", q=t.demo_q)
    except (TypeError, ValueError) as err:  # no demonstrator, or settings it cannot honour
        raise ConfigError(f"method=temporal on {cfg.env.name}: {err}") from None


def temporal_algorithm(cfg: TrainConfig, raw_env: Any, policy_fn: Callable, spec: ActionSpec,
                       demonstrator: Demonstrator | None = None,
                       episode_metrics: EpisodeMetrics | None = None) -> Algorithm:
    """`demonstrator`: the rule player that shares control (default: the env's, `temporal_demonstrator`); its
    `act` gives the action and log q of the steps it takes, its `label` the rule label of every step (needed
    by bc_target rule / rule_intent; without one the label columns are left out). The window's score is the
    env's episode score (`EpisodeMetrics`), negated for an env where lower is better."""
    t, p = cfg.temporal, cfg.ppo
    jacobian = log_half_width(spec)
    demo = demonstrator if demonstrator is not None else temporal_demonstrator(cfg, raw_env)
    if demo.label is None and t.bc_target != "taken":
        raise ConfigError(f"temporal.bc_target={t.bc_target!r} labels every step with the rule's clean action, but "
                         f"the demonstrator has no label (act only): use temporal.bc_target=taken")
    contract = episode_metrics if episode_metrics is not None else episode_metrics_of(raw_env)
    sign = 1.0 if contract.higher_is_better else -1.0
    demonstrator_act = jax.vmap(demo.act)
    label = jax.vmap(demo.label) if demo.label is not None else None
    # The distance metrics measure against the clean rule; with the env's own demonstrator and a rule_intent
    # target that is a second label (kept so that rule_distance and fire_gap mean what they meant before).
    reference = label
    if demonstrator is None and t.bc_target == "rule_intent":
        reference = jax.vmap(demonstrator_of(raw_env, label="rule").label)
    half_width = tuple(0.5 * (h - l) for l, h in zip(spec.low, spec.high))

    def init_schedule(key: jax.Array) -> TemporalState:
        full = jnp.zeros((), jnp.int32) if t.imitation_decay != "none" else None
        return TemporalState(phase.init_phase(t, p.num_envs), jnp.zeros((p.num_envs,), bool), full)

    def behaviour(model, env_state, schedule: TemporalState, key):
        means, log_std, logits = policy_fn(model, env_state.obs)
        # The policy draws with `key` itself, as PPO's behaviour does: at beta = 1 the rollout is PPO's.
        # (fold_in(key, 1) equals split(key)[1], which the policy's sample uses inside: start at 3.)
        action = distributions.sample(key, means, log_std, logits)
        log_prob = distributions.log_prob(action, means, log_std, logits)
        demo_action, log_q = demonstrator_act(env_state, jax.random.split(jax.random.fold_in(key, 3), p.num_envs))
        beta = phase.beta(schedule.phase, t)
        rl = rl_control(t.mixing, beta, env_state.info["steps"], schedule.control, jax.random.fold_in(key, 4),
                        t.block_steps, raw_env.horizon)
        col = rl[:, None]
        env_action = jnp.where(col, distributions.to_env(action, spec), demo_action)
        stored = jnp.where(col, action, distributions.from_env(demo_action, spec))
        behaviour_log_prob = jnp.where(rl, log_prob, log_q + jacobian)
        extras = {"demo": 1.0 - rl.astype(action.dtype)}
        if label is not None:  # the rule's clean action: the imitation target and the distance metrics' reference
            extras["rule"] = distributions.from_env(reference(env_state), spec)
            if t.bc_target != "taken":
                extras["bc_action"] = (extras["rule"] if reference is label
                                       else distributions.from_env(label(env_state), spec))
        return stored, env_action, behaviour_log_prob, extras, schedule.replace(control=rl)

    def loss(params, net, mb, schedule: TemporalState):
        value, metrics = temporal_loss(params, net, mb, p.clip_eps, p.vf_coef, p.ent_coef, schedule.phase.w_r,
                                       t.importance_sampling, p.normalize_advantage,
                                       LOG_Z_SIGN[t.log_z], z_form=t.z_form, demo_loss=t.demo_loss,
                                       imitation_coef=t.imitation_coef * imitation_scale(schedule.full_iterations, t),
                                       beta=phase.beta(schedule.phase, t), pg_coef=t.pg_coef,
                                       awr_temperature=t.awr_temperature, awr_max_weight=t.awr_max_weight,
                                       imitation_log_std=t.imitation_log_std,
                                       imitation_steps=t.imitation_steps, half_width=half_width)
        return value, {**metrics, "rl_fraction": 1.0 - mb["demo"].mean()}

    def scale_reward(schedule, tr, model, key):
        """The authors' +-100 per capture: the env's reward times reward_scale (the bootstrap of time-outs,
        already in the value's units, is left as it is)."""
        return {**tr, "reward": tr["reward"] + (t.reward_scale - 1.0) * tr["env_reward"]}, {}

    def update_schedule(schedule: TemporalState, finished: dict):
        new = phase.update_phase(schedule.phase, finished["done"], sign * finished["score"], finished["return"], t)
        # beta after this rollout's episodes (the next rollout's); rl_fraction is the share this one used.
        metrics = {"beta": phase.beta(new, t), "w_r": new.w_r, "window_score": new.window_score,
                   "phase_episodes": new.episodes.astype(jnp.float32)}
        full = schedule.full_iterations
        if full is not None:  # counts this iteration when it ends at beta 1: its SGD already sees the decay
            full = full + (phase.beta(new, t) >= 1.0).astype(jnp.int32)
            metrics["imitation_scale"] = jnp.asarray(imitation_scale(full, t), jnp.float32)
        return schedule.replace(phase=new, full_iterations=full), metrics

    data_keys = ("demo",) + (("rule",) if label is not None else ()) + (("bc_action",) if t.bc_target != "taken" else ())
    return Algorithm(init_schedule=init_schedule, behaviour=behaviour, loss=loss, update_schedule=update_schedule,
                     data_keys=data_keys, relabel=scale_reward if t.reward_scale != 1.0 else None)
