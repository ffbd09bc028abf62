"""What HER + demonstrations and SAIL add to the off-policy loop (`jaxphase.offpolicy.train`), as hooks.

The loop is DDPG-shaped: play whole episodes, store them, take gradient steps on a critic and an actor. A
method's `OffPolicyHooks` says what it changes: the critics (TD3's twins), the minibatch (demonstration or
teacher samples, HER's goal relabelling), the reward (SAIL's discriminator), the target action (TD3's
smoothing), when the actor and the targets move (TD3's delay), the actor's extra term (Q-filtered BC), and a
step after each rollout (SAIL's teacher buffer and discriminator). Each method's record names its builder.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax

from jaxphase.config import TrainConfig
from jaxphase.offpolicy import losses, replay, sail
from jaxphase.reward import discriminator as disc_lib


@dataclasses.dataclass(frozen=True)
class OffPolicyHooks:
    """A method of the off-policy loop. The callables are None where the method leaves the loop as it is.

    n_critics: 1 (DDPG) or 2 (TD3: the target's min over both).
    demo_episodes, demo_noise: the demonstrator's episodes the method starts from, and its noise.
    demo_batch: demonstration samples per minibatch (from the shared demonstration buffer, placed last).
    teacher_batch: teacher samples per minibatch (from `state.teacher`, placed last).
    relabel_goals: HER's "future" relabelling of every sampled part (a goal env).
    init_extra: (key, obs0, act0, demo_episodes, horizon) -> (teacher buffer, discriminator state).
    shaped_reward: (state, batch, normalised obs) -> the reward the critic learns.
    target_action: (next action, key) -> the target policy's action (TD3's smoothing).
    actor_steps: (state) -> whether this gradient step moves the actor (TD3's delay).
    targets_with_actor: the targets move with each actor step (TD3), else once per iteration (HER's DDPG).
    demo_term: (RL loss, actor's actions pi, Q(pi), minibatch, critic(obs, action), normalised obs, n_agent) ->
      (the actor's loss, (bc loss, kept share)) on the demonstration samples; None: the RL loss alone.
    after_store: (state, episodes, key, norm) -> (state, metrics), after the rollout is stored.
    """

    n_critics: int
    demo_episodes: int
    demo_noise: float
    demo_batch: int = 0
    teacher_batch: int = 0
    relabel_goals: bool = False
    init_extra: Callable | None = None
    shaped_reward: Callable | None = None
    target_action: Callable | None = None
    actor_steps: Callable | None = None
    targets_with_actor: bool = False
    demo_term: Callable | None = None
    after_store: Callable | None = None


def her_demos_hooks(cfg: TrainConfig, raw_env: Any) -> OffPolicyHooks:
    """DDPG + HER with a demonstration buffer whose samples get Q-filtered BC (Nair et al. 2018)."""
    h = cfg.her

    def demo_term(rl, pi, q_pi, batch, critic_apply, obs_n, n_agent):
        demo_pi, demo_a = pi[n_agent:], batch["action"][n_agent:]
        q_demo = critic_apply(obs_n[n_agent:], demo_a)[0]
        mask = losses.q_filter(q_demo, q_pi[n_agent:]) if h.q_filter else jnp.ones_like(q_demo)
        bc = losses.bc_loss(demo_pi, demo_a, jax.lax.stop_gradient(mask))
        return h.rl_coef * rl + h.bc_coef * bc, (bc, mask.mean())

    return OffPolicyHooks(n_critics=1, demo_episodes=h.demo_episodes, demo_noise=h.demo_noise,
                          demo_batch=h.demo_batch_size, relabel_goals=h.relabel == "future",
                          demo_term=demo_term if h.demo_batch_size else None)


def sail_hooks(cfg: TrainConfig, raw_env: Any) -> OffPolicyHooks:
    """TD3 on the env's reward plus a GAIL discriminator's logit, with SAIL's self-adaptive teacher buffer
    (Zhu et al. 2022)."""
    s, o = cfg.sail, cfg.offpolicy
    disc = disc_lib.Discriminator("gail", s.disc_hidden)
    disc_optimizer = optax.adam(s.disc_learning_rate)

    def init_extra(key, obs0, act0, demo_episodes, horizon):
        d_params = disc.init(key, {"obs": obs0, "action": act0}, jnp.zeros(()))
        teacher = replay.insert(replay.create(s.teacher_episodes(horizon), horizon, obs0.shape[-1], act0.shape[-1]),
                                demo_episodes)
        return teacher, (d_params, disc_optimizer.init(d_params))

    def shaped_reward(state, batch, obs_n):
        logit = disc.apply(state.disc[0], {"obs": obs_n, "action": batch["action"]}, jnp.zeros(()))
        return batch["reward"] + s.disc_coef * jax.lax.stop_gradient(logit)

    def train_discriminator(state, key, norm):
        """`disc_steps` GAIL steps, teacher samples against agent samples."""

        def one(d_state, k):
            k_a, k_t = jax.random.split(k)
            agent, teacher = replay.sample(state.replay, k_a, o.batch_size), replay.sample(state.teacher, k_t, o.batch_size)
            side = lambda b: {"obs": norm(state.obs_stats, b["obs"]), "action": b["action"],
                              "log_pi": jnp.zeros(b["reward"].shape)}
            params, opt, m = disc_lib.update(disc, disc_optimizer, d_state[0], d_state[1], side(agent), side(teacher))
            return (params, opt), m

        d_state, m = jax.lax.scan(one, state.disc, jax.random.split(key, s.disc_steps))
        return state.replace(disc=d_state), jax.tree.map(jnp.mean, m)

    def after_store(state, episodes, key, norm):
        teacher, taken = sail.replace_worse(state.teacher, episodes)
        state = state.replace(teacher=teacher)
        filled = jnp.arange(teacher.capacity) < teacher.count
        extra = {"teacher_entered": taken.astype(jnp.float32), "teacher_episodes": teacher.count.astype(jnp.float32),
                 "teacher_mean_return": jnp.sum(jnp.where(filled, teacher.ret, 0.0)) / teacher.count}
        if s.disc_steps:
            state, d_metrics = train_discriminator(state, key, norm)
            extra.update(d_metrics)
        return state, extra

    return OffPolicyHooks(
        n_critics=2, demo_episodes=s.demo_episodes, demo_noise=s.demo_noise, teacher_batch=s.teacher_batch_size,
        init_extra=init_extra, shaped_reward=shaped_reward if s.disc_coef != 0.0 else None,
        target_action=lambda a, k: losses.smoothed_action(a, k, o.target_noise, o.target_noise_clip),
        actor_steps=lambda state: state.updates % o.policy_delay == 0, targets_with_actor=True,
        after_store=after_store)
