"""Hindsight experience replay as pure functions: the "future" strategy of Andrychowicz et al. (2017).

A sampled transition (e, t) keeps its goal with probability 1 / (1 + k) and otherwise gets the goal achieved
at a uniformly drawn later step t' in [t + 1, length] of its episode (the achieved goal in obs[e, t'], the
state after step t' - 1). The desired goal is written into obs and next_obs, and the reward is recomputed
by the env's vectorised `compute_reward(achieved after the step, new goal)`, so any off-policy learner
can train on the batch.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from jaxphase.offpolicy.replay import EpisodeBuffer, gather, sample_indices

Slices = dict[str, tuple[int, int]]  # {"achieved_goal": (start, stop), "desired_goal": (start, stop)}


def future_p(k: int) -> float:
    """The share of relabelled transitions for k relabelled goals per original one."""
    return 1.0 - 1.0 / (1.0 + k)


def future_steps(key: jax.Array, t: jax.Array, length: jax.Array, k: int) -> tuple[jax.Array, jax.Array]:
    """(relabel mask, t') per sampled step: t' uniform in [t + 1, length], relabel with prob future_p(k)."""
    k_p, k_off = jax.random.split(key)
    relabel = jax.random.uniform(k_p, t.shape) < future_p(k)
    offset = jnp.floor(jax.random.uniform(k_off, t.shape) * (length - t)).astype(jnp.int32)
    return relabel, jnp.minimum(t + 1 + offset, length)


def with_goal(obs: jax.Array, goal: jax.Array, slices: Slices) -> jax.Array:
    """obs with its desired goal replaced by `goal`."""
    start, stop = slices["desired_goal"]
    return obs.at[..., start:stop].set(goal)


def achieved(obs: jax.Array, slices: Slices) -> jax.Array:
    start, stop = slices["achieved_goal"]
    return obs[..., start:stop]


def relabel(batch: dict, goal: jax.Array, mask: jax.Array, slices: Slices, compute_reward: Callable) -> dict:
    """`batch` with goal `goal` where `mask`, and every reward recomputed from (next achieved, goal)."""
    start, stop = slices["desired_goal"]
    new_goal = jnp.where(mask[:, None], goal, batch["obs"][:, start:stop])
    obs, next_obs = with_goal(batch["obs"], new_goal, slices), with_goal(batch["next_obs"], new_goal, slices)
    return {**batch, "obs": obs, "next_obs": next_obs,
            "reward": compute_reward(achieved(next_obs, slices), new_goal).astype(batch["reward"].dtype)}


def sample_her(buffer: EpisodeBuffer, key: jax.Array, n: int, k: int, slices: Slices,
               compute_reward: Callable) -> dict:
    """n transitions from `buffer`, relabelled with future goals (see the module docstring)."""
    k_idx, k_her = jax.random.split(key)
    e, t = sample_indices(buffer, k_idx, n)
    mask, t_future = future_steps(k_her, t, buffer.length[e], k)
    return relabel(gather(buffer, e, t), achieved(buffer.obs[e, t_future], slices), mask, slices, compute_reward)
