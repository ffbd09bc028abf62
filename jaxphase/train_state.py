"""The train state: one pytree with everything a training run needs to continue bit for bit."""

from __future__ import annotations

from typing import Any

import jax
from flax import struct


@struct.dataclass
class EpisodeStats:
    """Running sums of the episodes in progress, one entry per env."""

    ret: jax.Array  # return so far
    score: jax.Array  # blue captures - red captures so far (PyFlags' game score)
    success: jax.Array  # 1 once the episode succeeded (pyflags-reach), else 0


@struct.dataclass
class TrainState:
    params: Any
    opt_state: Any
    env_state: Any  # batched brax State of num_envs envs
    episodes: EpisodeStats
    rng: jax.Array
    iteration: jax.Array  # () int32
    env_steps: jax.Array  # () int32, transitions collected so far
    obs_stats: Any  # RunningStats of the observations (identity when normalisation is off)
    schedule: Any = None  # phasing schedule state (temporal/reward phasing fill it); None for PPO
