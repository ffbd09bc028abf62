"""The phase schedule: beta as a pure function of (schedule state, finished-episode scores).

Each schedule is one small function `on_episode(state, score, config) -> state`, applied to every finished
episode in order (time, then env). Adding a schedule = writing such a function and naming it in
`SCHEDULES`. Beta is kept as an integer number of advances, so that alpha x advances reaches exactly 1.
The adaptive IS-regulariser weight w_r follows the episode returns in the same pass.
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp
from flax import struct

from jaxphase.config import TemporalConfig


@struct.dataclass
class PhaseState:
    advances: jax.Array  # () int32: times beta went up by alpha
    window_sum: jax.Array  # () score sum of the current window
    window_count: jax.Array  # () int32 episodes in the current window
    window_score: jax.Array  # () mean score of the last completed window (NaN before the first)
    episodes: jax.Array  # () int32 finished episodes so far
    w_r: jax.Array  # () IS regulariser weight
    last_return: jax.Array  # () return of the previous finished episode (NaN before the first)


def init_phase(cfg: TemporalConfig) -> PhaseState:
    f = jnp.float32
    return PhaseState(advances=jnp.zeros((), jnp.int32), window_sum=jnp.zeros((), f),
                      window_count=jnp.zeros((), jnp.int32), window_score=jnp.full((), jnp.nan, f),
                      episodes=jnp.zeros((), jnp.int32), w_r=jnp.asarray(cfg.w_r_init, f),
                      last_return=jnp.full((), jnp.nan, f))


def beta(state: PhaseState, cfg: TemporalConfig) -> jax.Array:
    """The RL share: beta_init + alpha x advances, capped at 1 (snapped to 1 within float rounding)."""
    b = cfg.beta_init + cfg.alpha * state.advances.astype(jnp.float32)
    return jnp.where(b >= 1.0 - 1e-6, 1.0, b)


def _at_one(state: PhaseState, cfg: TemporalConfig) -> jax.Array:
    return beta(state, cfg) >= 1.0


def dynamic_step(state: PhaseState, score: jax.Array, cfg: TemporalConfig) -> PhaseState:
    """After every `window` episodes: advance if their mean score >= threshold, else stay (re-train)."""
    total = state.window_sum + score
    count = state.window_count + 1
    full = count >= cfg.window
    mean = total / count
    advance = full & (mean >= cfg.threshold) & ~_at_one(state, cfg)
    return state.replace(advances=state.advances + advance.astype(jnp.int32),
                         window_sum=jnp.where(full, 0.0, total), window_count=jnp.where(full, 0, count),
                         window_score=jnp.where(full, mean, state.window_score))


def fixed_step(state: PhaseState, score: jax.Array, cfg: TemporalConfig) -> PhaseState:
    """The ablation: advance every `fixed_interval` episodes whatever the score (window stats still kept)."""
    tracked = dynamic_step(state.replace(advances=jnp.zeros_like(state.advances)), score, cfg)
    tick = (state.episodes + 1) % cfg.fixed_interval == 0
    advance = tick & ~_at_one(state, cfg)
    return tracked.replace(advances=state.advances + advance.astype(jnp.int32))


SCHEDULES: dict[str, Callable[[PhaseState, jax.Array, TemporalConfig], PhaseState]] = {
    "dynamic": dynamic_step,
    "fixed": fixed_step,
}


def adapt_w_r(state: PhaseState, ret: jax.Array, cfg: TemporalConfig) -> PhaseState:
    """w_r / 10 when the episode's return improved on the previous episode's, x 10 otherwise, clipped."""
    improved = ret > state.last_return  # False for the first episode (NaN compares False)
    w_r = jnp.where(improved, state.w_r / 10.0, state.w_r * 10.0)
    return state.replace(w_r=jnp.clip(w_r, cfg.w_r_min, cfg.w_r_max), last_return=ret)


def on_episode(state: PhaseState, score: jax.Array, ret: jax.Array, cfg: TemporalConfig) -> PhaseState:
    state = SCHEDULES[cfg.schedule](state, score, cfg)
    state = adapt_w_r(state, ret, cfg)
    return state.replace(episodes=state.episodes + 1)


def update_phase(state: PhaseState, done: jax.Array, score: jax.Array, ret: jax.Array,
                 cfg: TemporalConfig) -> PhaseState:
    """Apply `on_episode` to each finished episode of a (T, N) rollout, in order (time, then env).

    The finished episodes are compacted first; a while loop then runs once per finished episode (a few per
    iteration), not once per transition.
    """
    done, score, ret = (x.reshape(-1) for x in (done, score, ret))
    n = jnp.sum(done > 0.5).astype(jnp.int32)
    (order,) = jnp.nonzero(done > 0.5, size=done.shape[0], fill_value=0)

    def body(carry):
        i, s = carry
        j = order[i]
        return i + 1, on_episode(s, score[j], ret[j], cfg)

    _, state = jax.lax.while_loop(lambda c: c[0] < n, body, (jnp.zeros((), jnp.int32), state))
    return state
