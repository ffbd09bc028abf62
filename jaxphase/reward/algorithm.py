"""Reward phasing as an `Algorithm` of the PPO loop: dense AIRL reward blended in, then phased out.

Per iteration: the rollout (the policy acts alone), `relabel` adds the discriminator's dense reward with
the schedule's weight to the target reward before GAE, PPO updates the policy with the learning rate and
entropy coefficient of the current phase, then `post_update` trains the discriminator on that rollout
against demonstration transitions (until beta = 1) and counts the update in the schedule. The
discriminator's parameters, its optimiser state, the phase and the demonstrations live in
`TrainState.schedule`, so a vmap over seeds gives each seed its own discriminator and beta.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax
from flax import struct

from jaxphase import distributions
from jaxphase.algorithm import Algorithm
from jaxphase.config import TrainConfig
from jaxphase.distributions import ActionSpec
from jaxphase.ppo.losses import ppo_loss
from jaxphase.ppo.rollout import policy_behaviour
from jaxphase.reward import discriminator as irl
from jaxphase.reward import schedule as phase
from jaxphase.reward.demonstrations import Demonstrations

DISC_FIELDS = ("obs", "action", "next_obs", "terminal")


@struct.dataclass
class RewardState:
    phase: phase.RewardPhase
    disc_params: Any
    disc_opt_state: Any
    demos: dict  # obs, action, next_obs, terminal: (M, ...) arrays


def reward_algorithm(cfg: TrainConfig, raw_env: Any, policy_fn: Callable, spec: ActionSpec,
                     demonstrations: Demonstrations) -> Algorithm:
    r, p = cfg.reward, cfg.ppo
    disc = irl.Discriminator(r.discriminator, r.disc_hidden, p.gamma)
    disc_optimizer = optax.adam(r.disc_learning_rate)
    demos = demonstrations.arrays()
    obs_size, act_size = demos["obs"].shape[1], demos["action"].shape[1]
    per_mb = p.batch_size // r.disc_minibatches

    def normalised(model, batch: dict) -> dict:
        stats = model[1]
        norm = stats.normalize if p.normalize_observations else (lambda x: x)
        return {**batch, "obs": norm(batch["obs"]), "next_obs": norm(batch["next_obs"])}

    def log_pi(model, batch: dict) -> jax.Array:
        means, log_std, logits = policy_fn(model, batch["obs"])
        return jax.lax.stop_gradient(distributions.log_prob(batch["action"], means, log_std, logits))

    def init_schedule(key: jax.Array) -> RewardState:
        dummy = {"obs": jnp.zeros((obs_size,)), "action": jnp.zeros((act_size,)), "next_obs": jnp.zeros((obs_size,)),
                 "terminal": jnp.zeros(())}
        params = disc.init(key, dummy, jnp.zeros(()))
        return RewardState(phase.init_phase(), params, disc_optimizer.init(params), demos)

    def relabel(schedule: RewardState, tr: dict, model, key: jax.Array) -> tuple[dict, dict]:
        batch = normalised(model, {k: tr[k] for k in DISC_FIELDS})
        # log pi at collection (tr["log_prob"]): the policy the discriminator was last trained against.
        logit = disc.apply(schedule.disc_params, batch, tr["log_prob"])
        dense = irl.dense_reward(logit, tr["log_prob"], r.irl_reward)
        w = phase.weight(schedule.phase, r)
        reward = phase.blend(tr["reward"], dense, w, r.variant, key)
        return {**tr, "reward": reward}, {"dense_reward": dense.mean(), "w": w,
                                          "blended_reward": reward.mean()}

    def train_discriminator(schedule: RewardState, tr: dict, model, key: jax.Array) -> tuple[RewardState, dict]:
        flat = jax.tree.map(lambda x: x.reshape((p.batch_size,) + x.shape[2:]), {k: tr[k] for k in DISC_FIELDS})
        flat = {**normalised(model, flat), "log_pi": log_pi(model, flat)}
        m = demos["obs"].shape[0]

        def epoch(carry, k):
            params, opt_state = carry
            k_perm, k_demo = jax.random.split(k)
            perm = jax.random.permutation(k_perm, p.batch_size).reshape(r.disc_minibatches, per_mb)
            idx = jax.random.randint(k_demo, (r.disc_minibatches, per_mb), 0, m)
            demo = {f: schedule.demos[f][idx] for f in DISC_FIELDS}
            demo = {**normalised(model, demo), "log_pi": log_pi(model, demo)}
            pol = jax.tree.map(lambda x: x[perm], flat)

            def step(c, mbs):
                prm, st = c
                prm, st, met = irl.update(disc, disc_optimizer, prm, st, mbs[0], mbs[1])
                return (prm, st), met

            (params, opt_state), met = jax.lax.scan(step, (params, opt_state), (pol, demo))
            return (params, opt_state), met

        (params, opt_state), met = jax.lax.scan(epoch, (schedule.disc_params, schedule.disc_opt_state),
                                                jax.random.split(key, r.disc_epochs))
        return schedule.replace(disc_params=params, disc_opt_state=opt_state), {k: v.mean() for k, v in met.items()}

    def post_update(schedule: RewardState, tr: dict, model, key: jax.Array) -> tuple[RewardState, dict]:
        active = phase.beta(schedule.phase, r) < 1.0
        trained, met = train_discriminator(schedule, tr, model, key)
        # Stopped at beta = 1: the trained copy is dropped (under a vmap over seeds both branches run anyway).
        keep = lambda a, b: jax.tree.map(lambda x, y: jnp.where(active, x, y), a, b)
        schedule = schedule.replace(disc_params=keep(trained.disc_params, schedule.disc_params),
                                    disc_opt_state=keep(trained.disc_opt_state, schedule.disc_opt_state))
        met = {k: jnp.where(active, v, jnp.nan) for k, v in met.items()}
        new_phase = phase.advance(schedule.phase, r)
        return schedule.replace(phase=new_phase), {**met, "beta": phase.beta(new_phase, r),
                                                   "disc_active": active.astype(jnp.float32)}

    def hyperparameters(schedule: RewardState) -> dict:
        return phase.hyperparameters(schedule.phase, r, p)

    def loss(params, net, mb, schedule: RewardState):
        ent_coef = phase.hyperparameters(schedule.phase, r, p)["ent_coef"]
        return ppo_loss(params, net, mb, p.clip_eps, p.vf_coef, ent_coef, p.normalize_advantage)

    return Algorithm(init_schedule=init_schedule, behaviour=policy_behaviour(policy_fn, spec), loss=loss,
                     update_schedule=lambda schedule, finished: (schedule, {}), relabel=relabel,
                     post_update=post_update, hyperparameters=hyperparameters, needs_next_obs=True)
