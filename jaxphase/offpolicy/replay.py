"""A replay of whole episodes, as a pytree in the train state (jittable, vmappable over seeds).

Why not Brax's `replay_buffers` or flashbax: HER samples a transition (episode e, step t) together with the
goal achieved at a later step t' of the same episode, and SAIL replaces the episode with the lowest return.
Brax's queues sample whole items, so an episode item would gather horizon x more data than the transition
needed (2048 x on PyFlags), and they cannot replace a chosen item; flashbax (0.1.3) pulls in gcsfs and the
Google Cloud client libraries, which this project does not otherwise need. This buffer stores episodes as
(E, T, ...) arrays and gathers single rows.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class EpisodeBuffer:
    obs: jax.Array  # (E, T + 1, obs_size): the observations of each step and the one after the last step
    action: jax.Array  # (E, T, action_size), in [-1, 1]
    reward: jax.Array  # (E, T), the env's reward
    terminal: jax.Array  # (E, T), 1 where the episode terminated (not timed out) at that step
    length: jax.Array  # (E,) int32 valid steps of each slot (0: empty)
    ret: jax.Array  # (E,) each episode's return (what SAIL ranks by)
    position: jax.Array  # () int32, the next slot written
    count: jax.Array  # () int32, slots filled

    @property
    def capacity(self) -> int:
        return self.obs.shape[0]

    @property
    def horizon(self) -> int:
        return self.action.shape[1]


def create(capacity: int, horizon: int, obs_size: int, action_size: int) -> EpisodeBuffer:
    """An empty buffer of `capacity` episodes of `horizon` steps."""
    f = jnp.float32
    return EpisodeBuffer(obs=jnp.zeros((capacity, horizon + 1, obs_size), f),
                         action=jnp.zeros((capacity, horizon, action_size), f), reward=jnp.zeros((capacity, horizon), f),
                         terminal=jnp.zeros((capacity, horizon), f), length=jnp.zeros((capacity,), jnp.int32),
                         ret=jnp.full((capacity,), -jnp.inf, f), position=jnp.zeros((), jnp.int32),
                         count=jnp.zeros((), jnp.int32))


def insert(buffer: EpisodeBuffer, episodes: dict) -> EpisodeBuffer:
    """Write n episodes (dict of obs (n, T+1, D), action, reward, terminal (n, T), length (n,)) into the
    next n slots, overwriting the oldest once full."""
    n = episodes["action"].shape[0]
    slots = (buffer.position + jnp.arange(n)) % buffer.capacity
    return write_slots(buffer, slots, episodes).replace(position=(buffer.position + n) % buffer.capacity,
                                                   count=jnp.minimum(buffer.count + n, buffer.capacity))


def write_slots(buffer: EpisodeBuffer, slots: jax.Array, episodes: dict) -> EpisodeBuffer:
    ret = episode_returns(episodes)
    return buffer.replace(obs=buffer.obs.at[slots].set(episodes["obs"]),
                          action=buffer.action.at[slots].set(episodes["action"]),
                          reward=buffer.reward.at[slots].set(episodes["reward"]),
                          terminal=buffer.terminal.at[slots].set(episodes["terminal"]),
                          length=buffer.length.at[slots].set(episodes["length"].astype(jnp.int32)),
                          ret=buffer.ret.at[slots].set(ret))


def episode_returns(episodes: dict) -> jax.Array:
    """(n,) undiscounted return of each episode over its valid steps."""
    t = jnp.arange(episodes["reward"].shape[-1])
    return jnp.sum(jnp.where(t < episodes["length"][..., None], episodes["reward"], 0.0), axis=-1)


def from_episodes(episodes: dict) -> EpisodeBuffer:
    """A full buffer holding exactly `episodes` (the demonstration and teacher buffers)."""
    n, horizon, action_size = episodes["action"].shape
    return insert(create(n, horizon, episodes["obs"].shape[-1], action_size), episodes)


def sample_indices(buffer: EpisodeBuffer, key: jax.Array, n: int) -> tuple[jax.Array, jax.Array]:
    """n (episode, step) pairs: an episode uniformly among the filled slots, then a step uniformly among its
    valid ones (HER's sampler; with equal lengths this is uniform over transitions)."""
    k_e, k_t = jax.random.split(key)
    e = jax.random.randint(k_e, (n,), 0, jnp.maximum(buffer.count, 1))
    u = jax.random.uniform(k_t, (n,))
    t = jnp.minimum(jnp.floor(u * buffer.length[e]).astype(jnp.int32), jnp.maximum(buffer.length[e] - 1, 0))
    return e, t


def gather(buffer: EpisodeBuffer, e: jax.Array, t: jax.Array) -> dict:
    """The transitions (e, t): obs, action, reward, next_obs, terminal."""
    return {"obs": buffer.obs[e, t], "action": buffer.action[e, t], "reward": buffer.reward[e, t],
            "next_obs": buffer.obs[e, t + 1], "terminal": buffer.terminal[e, t]}


def sample(buffer: EpisodeBuffer, key: jax.Array, n: int) -> dict:
    """n uniformly drawn transitions (no relabelling)."""
    e, t = sample_indices(buffer, key, n)
    return gather(buffer, e, t)
