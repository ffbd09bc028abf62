"""Collect a (T, N) rollout with `lax.scan` over a vmapped Brax-API env, resetting finished envs."""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from envs.contract import EpisodeMetrics, episode_metrics_of
from jaxphase import distributions
from jaxphase.distributions import ActionSpec
from jaxphase.train_state import EpisodeStats


def select_reset(done: jax.Array, reset_state, state):
    """Per env: the fresh state where done, else the continuing one."""

    def pick(a, b):
        mask = done.reshape(done.shape + (1,) * (a.ndim - done.ndim)) > 0.5
        return jnp.where(mask, a, b)

    return jax.tree.map(pick, reset_state, state)


def policy_behaviour(policy_fn: Callable, spec: ActionSpec) -> Callable:
    """PPO's behaviour: the policy acts in every env. See `make_rollout` for the signature."""

    def act(model, env_state, behaviour, key):
        means, log_std, logits = policy_fn(model, env_state.obs)
        action = distributions.sample(key, means, log_std, logits)
        log_prob = distributions.log_prob(action, means, log_std, logits)
        return action, distributions.to_env(action, spec), log_prob, {}, behaviour

    return act


def make_rollout(env, act_fn: Callable, value_fn: Callable, num_envs: int, unroll_length: int, gamma: float,
                 store_next_obs: bool = False, episode_metrics: EpisodeMetrics | None = None):
    """Returns rollout(model, env_state, episodes, behaviour, key)
    -> (env_state, episodes, behaviour, transitions, finished).

    act_fn(model, env_state, behaviour, key) -> (stored action, env action, behaviour log-prob, extras,
    behaviour) chooses the actions of a step (`policy_behaviour` for PPO; temporal phasing mixes in the
    demonstrator); `behaviour` is whatever state it carries between steps, `extras` a dict stored with the
    transition. value_fn(model, obs) -> value only where an env timed out (the caller evaluates the critic
    on the stored observations in one batch).

    `env` is the raw env wrapped in Brax's EpisodeWrapper (time limit) but not auto-reset: this rollout
    resets finished envs itself so it can read the final observation and bootstrap time-outs
    (reward + gamma * V(final obs)).

    With `store_next_obs` each transition also keeps `next_obs` (the observation after the step, before any
    reset) and `terminal` (done and not a time-out), which a discriminator of (s, s') needs.
    The episodes are scored by the env's `EpisodeMetrics` (`episode_metrics`, else the env's own attribute):
    `finished["score"]` its episode score, `finished["success"]` whether it succeeded, `finished["step_success"]`
    the per-step success (0 where it has none).
    """
    contract = episode_metrics if episode_metrics is not None else episode_metrics_of(env)
    v_step = jax.vmap(env.step)
    v_reset = jax.vmap(env.reset)

    def step(carry, key):
        model, env_state, episodes, behaviour = carry  # model: what act_fn and value_fn take first
        k_act, k_reset = jax.random.split(key)
        obs = env_state.obs
        action, env_action, log_prob, extras, behaviour = act_fn(model, env_state, behaviour, k_act)
        nxt = v_step(env_state, env_action)
        done = nxt.done
        truncation = nxt.info["truncation"]
        # Only steps where some env timed out need V(final obs); under a vmap over seeds `cond` becomes a
        # select and both sides run, which is still correct.
        final_value = jax.lax.cond(
            jnp.any(truncation > 0), lambda: value_fn(model, nxt.obs), lambda: jnp.zeros_like(done)
        )
        reward = nxt.reward + gamma * truncation * final_value

        metrics = nxt.metrics
        ret = episodes.ret + nxt.reward
        score = episodes.score + contract.step_score(nxt.reward, metrics)
        step_success = contract.step_success(nxt.reward, metrics)
        success = jnp.maximum(episodes.success, step_success)
        finished = {"done": done, "return": ret, "score": score, "success": success,
                    "step_success": step_success}
        keep = 1.0 - done
        episodes = EpisodeStats(ret * keep, score * keep, success * keep)

        env_state = jax.lax.cond(
            jnp.any(done > 0),
            lambda: select_reset(done, v_reset(jax.random.split(k_reset, num_envs)), nxt),
            lambda: nxt,
        )
        transition = {"obs": obs, "action": action, "log_prob": log_prob, "reward": reward, "done": done,
                      "env_reward": nxt.reward, **extras}
        if store_next_obs:
            transition.update(next_obs=nxt.obs, terminal=done * (1.0 - truncation))
        return (model, env_state, episodes, behaviour), (transition, finished)

    def rollout(model, env_state, episodes, behaviour, key):
        (_, env_state, episodes, behaviour), (transitions, finished) = jax.lax.scan(
            step, (model, env_state, episodes, behaviour), jax.random.split(key, unroll_length)
        )
        return env_state, episodes, behaviour, transitions, finished

    return rollout
