"""The phase schedule: beta as a pure function of (schedule state, finished-episode scores).

Each schedule is one small function `f(state, score, fresh, config) -> state`, applied to every finished
episode in order (time, then env); `fresh` is False for an episode that began before the latest advance
of beta (played partly at the old beta), which the dynamic step leaves out of its window. Adding a
schedule = writing such a function and naming it in `SCHEDULES`. Beta is kept as an integer number of
advances, so that alpha x advances reaches exactly 1 (`beta_update: double`, the authors' beta <- 2 beta +
alpha, gives beta_k = (beta_0 + alpha) 2^k - alpha: 0, 0.1, 0.3, 0.7, 1). The adaptive IS-regulariser weight
w_r follows each env's episode returns in the same pass (`w_r_adapt: false` holds it at w_r_init, as the
authors' graph does).
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp
from flax import struct

from jaxphase.config import TemporalConfig


@struct.dataclass
class PhaseState:
    advances: jax.Array  # () int32: windows passed so far (beta's steps; see `beta`)
    window_sum: jax.Array  # () score sum of the current window
    window_count: jax.Array  # () int32 episodes in the current window
    window_score: jax.Array  # () mean score of the last completed window (NaN before the first)
    episodes: jax.Array  # () int32 finished episodes so far
    w_r: jax.Array  # () IS regulariser weight
    last_return: jax.Array  # (num_envs,) return of each env's previous episode (NaN before its first)
    started_at: jax.Array  # (num_envs,) int32: `advances` when each env's running episode began
    windows: jax.Array  # () int32 windows closed so far (dynamic step)
    windows_total: jax.Array  # () sum of their scores (the running-mean bar's numerator)


def init_phase(cfg: TemporalConfig, num_envs: int) -> PhaseState:
    f = jnp.float32
    return PhaseState(advances=jnp.zeros((), jnp.int32), window_sum=jnp.zeros((), f),
                      window_count=jnp.zeros((), jnp.int32), window_score=jnp.full((), jnp.nan, f),
                      episodes=jnp.zeros((), jnp.int32), w_r=jnp.asarray(cfg.w_r_init, f),
                      last_return=jnp.full((num_envs,), jnp.nan, f), started_at=jnp.zeros((num_envs,), jnp.int32),
                      windows=jnp.zeros((), jnp.int32), windows_total=jnp.zeros((), f))


def beta(state: PhaseState, cfg: TemporalConfig) -> jax.Array:
    """The RL share after `advances` passes, capped at 1 (snapped to 1 within float rounding):
    beta_init + alpha k ("add") or (beta_init + alpha) 2^k - alpha ("double")."""
    k = state.advances.astype(jnp.float32)
    if cfg.beta_update == "double":
        b = (cfg.beta_init + cfg.alpha) * jnp.exp2(k) - cfg.alpha
    else:
        b = cfg.beta_init + cfg.alpha * k
    return jnp.where(b >= 1.0 - 1e-6, 1.0, b)


def _at_one(state: PhaseState, cfg: TemporalConfig) -> jax.Array:
    return beta(state, cfg) >= 1.0


def _window(state: PhaseState, score: jax.Array, counted: jax.Array, cfg: TemporalConfig):
    """Add the episode to the window when `counted`; returns (state, the window just closed, its mean)."""
    total = state.window_sum + jnp.where(counted, score, 0.0)
    count = state.window_count + counted.astype(jnp.int32)
    full = counted & (count >= cfg.window)
    mean = total / jnp.maximum(count, 1)
    state = state.replace(window_sum=jnp.where(full, 0.0, total), window_count=jnp.where(full, 0, count),
                          window_score=jnp.where(full, mean, state.window_score))
    return state, full, mean


def pass_bar(state: PhaseState, cfg: TemporalConfig) -> jax.Array:
    """The score a closing window must reach: the threshold, or ("running_mean") the larger of the threshold
    and the mean of all earlier windows' scores, passed or failed (the threshold alone before any)."""
    if cfg.pass_bar == "running_mean":
        earlier = state.windows_total / jnp.maximum(state.windows, 1).astype(state.windows_total.dtype)
        return jnp.where(state.windows > 0, jnp.maximum(cfg.threshold, earlier), cfg.threshold)
    return jnp.asarray(cfg.threshold, state.windows_total.dtype)


def dynamic_step(state: PhaseState, score: jax.Array, fresh: jax.Array, cfg: TemporalConfig) -> PhaseState:
    """After every `window` fresh episodes: advance if their mean score reaches the bar, else stay
    (re-train); with `free_first_window` the first window advances whatever its score."""
    bar = pass_bar(state, cfg)
    state, full, mean = _window(state, score, fresh, cfg)
    passed = (mean >= bar) | (cfg.free_first_window & (state.windows == 0))
    advance = full & passed & ~_at_one(state, cfg)
    return state.replace(advances=state.advances + advance.astype(jnp.int32),
                         windows=state.windows + full.astype(jnp.int32),
                         windows_total=state.windows_total + jnp.where(full, mean, 0.0))


def fixed_step(state: PhaseState, score: jax.Array, fresh: jax.Array, cfg: TemporalConfig) -> PhaseState:
    """The ablation: advance every `fixed_interval` episodes whatever the score (window kept for the logs)."""
    state, _, _ = _window(state, score, jnp.ones((), bool), cfg)
    tick = (state.episodes + 1) % cfg.fixed_interval == 0
    advance = tick & ~_at_one(state, cfg)
    return state.replace(advances=state.advances + advance.astype(jnp.int32))


SCHEDULES: dict[str, Callable[[PhaseState, jax.Array, jax.Array, TemporalConfig], PhaseState]] = {
    "dynamic": dynamic_step,
    "fixed": fixed_step,
}


def adapt_w_r(state: PhaseState, env: jax.Array, ret: jax.Array, cfg: TemporalConfig) -> PhaseState:
    """w_r / 10 when the episode's return beats the same env's previous episode, x 10 when it does not
    (ties included, as the spec's "otherwise"); unchanged for an env's first episode; clipped."""
    previous = state.last_return[env]
    improved = ret > previous
    w_r = jnp.where(improved, state.w_r / 10.0, state.w_r * 10.0)
    w_r = jnp.where(jnp.isnan(previous), state.w_r, jnp.clip(w_r, cfg.w_r_min, cfg.w_r_max))
    if not cfg.w_r_adapt:
        w_r = state.w_r
    return state.replace(w_r=w_r, last_return=state.last_return.at[env].set(ret))


def on_episode(state: PhaseState, env: jax.Array, score: jax.Array, ret: jax.Array, fresh: jax.Array,
               cfg: TemporalConfig) -> PhaseState:
    """One finished episode of env `env`: the schedule step, then w_r, then the episode count."""
    state = SCHEDULES[cfg.schedule](state, score, fresh, cfg)
    state = adapt_w_r(state, env, ret, cfg)
    return state.replace(episodes=state.episodes + 1)


def update_phase(state: PhaseState, done: jax.Array, score: jax.Array, ret: jax.Array,
                 cfg: TemporalConfig) -> PhaseState:
    """Apply `on_episode` to each finished episode of a (T, N) rollout, in order (time, then env).

    An episode is fresh when it began at the current number of advances. Episodes that begin inside this
    rollout are played at the rollout's beta, so a finishing env's next episode is tagged with the advances
    the rollout started with. The finished episodes are compacted first; a while loop then runs once per
    finished episode (a few per iteration), not once per transition.
    """
    num_envs = done.shape[1]
    rollout_advances = state.advances
    done, score, ret = (x.reshape(-1) for x in (done, score, ret))
    n = jnp.sum(done > 0.5).astype(jnp.int32)
    (order,) = jnp.nonzero(done > 0.5, size=done.shape[0], fill_value=0)

    def body(carry):
        i, s = carry
        j = order[i]
        env = j % num_envs
        fresh = s.started_at[env] == s.advances
        s = on_episode(s, env, score[j], ret[j], fresh, cfg)
        return i + 1, s.replace(started_at=s.started_at.at[env].set(rollout_advances))

    _, state = jax.lax.while_loop(lambda c: c[0] < n, body, (jnp.zeros((), jnp.int32), state))
    return state
