"""Reward phasing as an `Algorithm` of the PPO loop: dense AIRL reward blended in, then phased out.

Per iteration: the rollout (the policy acts alone), (with `reward.disc_update: before_reward`, the authors'
order: the discriminator's update on this rollout first), `relabel` adds the discriminator's dense reward with
the schedule's weight to the target reward before GAE, PPO updates the policy with the learning rate and
entropy coefficient of the current phase, then `post_update` trains the discriminator on that rollout
against demonstration transitions (until beta = 1) and counts the update in the schedule. The
discriminator's parameters, its optimiser state, the phase and (with `reward.disc_replay`) a replay of
past policy rollouts live in `TrainState.schedule`, so a vmap over seeds gives each seed its own
discriminator and beta. The demonstrations are the algorithm's `shared` arrays: one copy given to every
seed's iteration (the driver passes them unbatched to the vmapped chunk), not a copy per seed.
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
    replay: Any = None  # reward.disc_replay > 0: {DISC_FIELDS: (K, batch, ...)} past policy rollouts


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
        replay = None
        if r.disc_replay:
            replay = {k: jnp.zeros((r.disc_replay, p.batch_size) + v.shape) for k, v in dummy.items()}
        return RewardState(phase.init_phase(r), params, disc_optimizer.init(params), replay)

    def relabel(schedule: RewardState, tr: dict, model, key: jax.Array) -> tuple[dict, dict]:
        batch = normalised(model, {k: tr[k] for k in DISC_FIELDS})
        # log pi at collection (tr["log_prob"]): the policy the discriminator was last trained against.
        logit = disc.apply(schedule.disc_params, batch, tr["log_prob"])
        dense = irl.dense_reward(logit, tr["log_prob"], r.irl_reward)
        w = phase.weight(schedule.phase, r)
        reward = phase.blend(tr["reward"], dense, w, r.variant, key)
        return {**tr, "reward": reward}, {"dense_reward": dense.mean(), "w": w,
                                          "blended_reward": reward.mean()}

    def train_discriminator(schedule: RewardState, tr: dict, model, key: jax.Array,
                            demos: dict) -> tuple[RewardState, dict]:
        flat = jax.tree.map(lambda x: x.reshape((p.batch_size,) + x.shape[2:]), {k: tr[k] for k in DISC_FIELDS})
        replay = schedule.replay
        if replay is not None:  # the newest rollout replaces the oldest; draw from all filled slots
            slot = schedule.phase.updates % r.disc_replay
            replay = jax.tree.map(lambda buf, x: buf.at[slot].set(x), replay, flat)
            filled = jnp.minimum(schedule.phase.updates + 1, r.disc_replay)
            pool = jax.tree.map(lambda buf: buf.reshape((r.disc_replay * p.batch_size,) + buf.shape[2:]), replay)
        m = demos["obs"].shape[0]

        def epoch(carry, k):
            params, opt_state = carry
            k_perm, k_demo = jax.random.split(k)
            if replay is None:
                idx_pol = jax.random.permutation(k_perm, p.batch_size).reshape(r.disc_minibatches, per_mb)
                pol = jax.tree.map(lambda x: x[idx_pol], flat)
            else:
                idx_pol = jax.random.randint(k_perm, (r.disc_minibatches, per_mb), 0, filled * p.batch_size)
                pol = jax.tree.map(lambda x: x[idx_pol], pool)
            pol = {**normalised(model, pol), "log_pi": log_pi(model, pol)}
            idx = jax.random.randint(k_demo, (r.disc_minibatches, per_mb), 0, m)
            demo = {f: demos[f][idx] for f in DISC_FIELDS}
            demo = {**normalised(model, demo), "log_pi": log_pi(model, demo)}

            def step(c, mbs):
                prm, st = c
                prm, st, met = irl.update(disc, disc_optimizer, prm, st, mbs[0], mbs[1], r.disc_label_smoothing,
                                          r.disc_grad_penalty)
                return (prm, st), met

            (params, opt_state), met = jax.lax.scan(step, (params, opt_state), (pol, demo))
            return (params, opt_state), met

        (params, opt_state), met = jax.lax.scan(epoch, (schedule.disc_params, schedule.disc_opt_state),
                                                jax.random.split(key, r.disc_epochs))
        return (schedule.replace(disc_params=params, disc_opt_state=opt_state, replay=replay),
                {k: v.mean() for k, v in met.items()})

    def discriminator_step(schedule: RewardState, tr: dict, model, key: jax.Array,
                           demos: dict) -> tuple[RewardState, dict]:
        active = phase.beta(schedule.phase, r) < 1.0
        trained, met = train_discriminator(schedule, tr, model, key, demos)
        # Stopped at beta = 1: the trained copy is dropped (under a vmap over seeds both branches run anyway).
        keep = lambda a, b: jax.tree.map(lambda x, y: jnp.where(active, x, y), a, b)
        schedule = schedule.replace(disc_params=keep(trained.disc_params, schedule.disc_params),
                                    disc_opt_state=keep(trained.disc_opt_state, schedule.disc_opt_state),
                                    replay=trained.replay)
        met = {k: jnp.where(active, v, jnp.nan) for k, v in met.items()}
        return schedule, {**met, "disc_active": active.astype(jnp.float32)}

    before = r.disc_update == "before_reward"

    def pre_relabel(schedule: RewardState, tr: dict, model, key: jax.Array,
                    demos: dict) -> tuple[RewardState, dict]:
        return discriminator_step(schedule, tr, model, key, demos)

    def post_update(schedule: RewardState, tr: dict, model, key: jax.Array,
                    demos: dict) -> tuple[RewardState, dict]:
        met = {}
        if not before:
            schedule, met = discriminator_step(schedule, tr, model, key, demos)
        new_phase = schedule.phase
        if r.dense_until == "target_reward":  # this rollout's env reward may stop the dense reward for good
            new_phase = phase.note_target_reward(new_phase, tr["env_reward"].mean(), r)
        new_phase = phase.advance(new_phase, r)
        return schedule.replace(phase=new_phase), {**met, "beta": phase.beta(new_phase, r)}

    def hyperparameters(schedule: RewardState) -> dict:
        return phase.hyperparameters(schedule.phase, r, p)

    def loss(params, net, mb, schedule: RewardState):
        ent_coef = phase.hyperparameters(schedule.phase, r, p)["ent_coef"]
        return ppo_loss(params, net, mb, p.clip_eps, p.vf_coef, ent_coef, p.normalize_advantage)

    return Algorithm(init_schedule=init_schedule, behaviour=policy_behaviour(policy_fn, spec), loss=loss,
                     update_schedule=lambda schedule, finished: (schedule, {}), relabel=relabel,
                     post_update=post_update, hyperparameters=hyperparameters, needs_next_obs=True, shared=demos,
                     pre_relabel=pre_relabel if before else None)
