"""The reward-phasing schedule and blend: pure functions of a small state, applied once per PPO update.

beta starts at 1 - `w_init` (0 by default: the appendix) and grows by alpha every `update_every` PPO updates; from `late_beta` on (when
`late_phase`) by `late_alpha`, and the learning rate and entropy coefficient switch to their late values
(appendix A.2: "after 75% of reward phasing"). beta is kept as two integer counts of advances (early and
late), so that it lands on the thresholds and on 1 without float drift. The weight of the dense reward is
w = 1 - beta; V1 ("constant") adds w r_IRL to the target reward, V2 ("random") adds r_IRL with probability w.

With `dense_until: target_reward` (an option, not the appendix) beta jumps to 1 for good after the first PPO
update whose rollout's mean env reward per step reached `dense_until_level`: the dense reward is kept only
until the sparse target reward has appeared. The flag that records it exists only when the option is on, so the
schedule state of the appendix's runs (and their checkpoints) keeps its structure.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from jaxphase.config import PPOConfig, RewardConfig

_EPS = 1e-6  # float32 rounding of alpha x advances


@struct.dataclass
class RewardPhase:
    updates: jax.Array  # () int32 PPO updates so far
    early: jax.Array  # () int32 advances by alpha
    late: jax.Array  # () int32 advances by late_alpha
    stopped: jax.Array | None = None  # () bool, dense_until target_reward only: the target reward has appeared


def init_phase(cfg: RewardConfig | None = None) -> RewardPhase:
    z = jnp.zeros((), jnp.int32)
    stopped = jnp.zeros((), bool) if cfg is not None and cfg.dense_until == "target_reward" else None
    return RewardPhase(updates=z, early=z, late=z, stopped=stopped)


def beta(state: RewardPhase, cfg: RewardConfig) -> jax.Array:
    """1 - w_init (0 by default) plus the advances so far, landing exactly on 1; 1 once stopped."""
    b = (1.0 - cfg.w_init) + cfg.alpha * state.early.astype(jnp.float32) + cfg.late_alpha * state.late.astype(jnp.float32)
    b = jnp.where(b >= 1.0 - _EPS, 1.0, b)
    return b if state.stopped is None else jnp.where(state.stopped, 1.0, b)


def in_late_phase(state: RewardPhase, cfg: RewardConfig) -> jax.Array:
    return jnp.asarray(cfg.late_phase) & (beta(state, cfg) >= cfg.late_beta - _EPS)


def weight(state: RewardPhase, cfg: RewardConfig) -> jax.Array:
    """w = 1 - beta, the dense reward's weight (V1) or frequency (V2)."""
    return 1.0 - beta(state, cfg)


def advance(state: RewardPhase, cfg: RewardConfig) -> RewardPhase:
    """Count one PPO update; every `update_every`-th one moves beta up by the current step (capped at 1)."""
    updates = state.updates + 1
    tick = (updates % cfg.update_every == 0) & (beta(state, cfg) < 1.0)
    late = in_late_phase(state, cfg)
    return state.replace(updates=updates, early=state.early + (tick & ~late).astype(jnp.int32),
                         late=state.late + (tick & late).astype(jnp.int32))


def note_target_reward(state: RewardPhase, mean_env_reward: jax.Array, cfg: RewardConfig) -> RewardPhase:
    """dense_until target_reward: stop the dense reward for good once a rollout's mean env reward per step
    reached dense_until_level (a no-op for the appendix's schedule)."""
    if state.stopped is None:
        return state
    return state.replace(stopped=state.stopped | (mean_env_reward >= cfg.dense_until_level))


def hyperparameters(state: RewardPhase, cfg: RewardConfig, ppo: PPOConfig) -> dict[str, jax.Array]:
    """The learning rate and entropy coefficient in force (the late values from late_beta on)."""
    late = in_late_phase(state, cfg)
    return {"learning_rate": jnp.where(late, cfg.late_learning_rate, ppo.learning_rate),
            "ent_coef": jnp.where(late, cfg.late_ent_coef, ppo.ent_coef)}


def blend(target: jax.Array, dense: jax.Array, w: jax.Array, variant: str, key: jax.Array) -> jax.Array:
    """The reward PPO trains on: target + w dense (V1) or target + Bernoulli(w) dense (V2), per transition."""
    if variant == "constant":
        return target + w * dense
    if variant == "random":
        return target + jax.random.bernoulli(key, w, dense.shape).astype(dense.dtype) * dense
    raise ValueError(f"reward.variant={variant!r}: allowed constant, random")
