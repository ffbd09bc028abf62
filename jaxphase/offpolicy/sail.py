"""SAIL's self-adaptive teacher buffer (Zhu et al. 2022): an agent episode whose return beats the worst
teacher episode enters the buffer, into a free slot while there is one and in place of the worst after
that, so the buffer the discriminator imitates improves with the agent."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxphase.offpolicy.replay import EpisodeBuffer, episode_returns, write_slots


def replace_worse(teacher: EpisodeBuffer, episodes: dict) -> tuple[EpisodeBuffer, jax.Array]:
    """Offer the n `episodes` one by one (ties keep the teacher's). Returns the buffer and how many entered."""
    returns = episode_returns(episodes)
    slots = jnp.arange(teacher.capacity)

    def offer(carry, i):
        buf, taken = carry
        kept = jnp.where(slots < buf.count, buf.ret, jnp.inf)
        better = returns[i] > jnp.min(kept)
        free = buf.count < buf.capacity
        slot = jnp.where(free, buf.count, jnp.argmin(kept))
        written = write_slots(buf, slot[None], jax.tree.map(lambda x: x[i][None], episodes))
        written = written.replace(count=jnp.where(free, buf.count + 1, buf.count),
                                  position=jnp.where(free, (buf.count + 1) % buf.capacity, buf.position))
        buf = jax.tree.map(lambda new, old: jnp.where(better, new, old), written, buf)
        return (buf, taken + better.astype(jnp.int32)), None

    (teacher, taken), _ = jax.lax.scan(offer, (teacher, jnp.zeros((), jnp.int32)), jnp.arange(returns.shape[0]))
    return teacher, taken
