"""The PyFlags game state: one flax dataclass, a pytree that jit, vmap and scan carry."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct


@struct.dataclass
class Events:
    """What happened in the last step, per tank (index 0 blue, 1 red)."""

    fired: jax.Array  # (2,) bool
    hit: jax.Array  # (2,) bool: died this step
    respawned: jax.Array  # (2,) bool
    picked_up: jax.Array  # (2,) bool: picked up the enemy flag
    dropped: jax.Array  # (2,) bool: died carrying the enemy flag
    captured: jax.Array  # (2,) bool

    @classmethod
    def none(cls) -> "Events":
        no = jnp.zeros((2,), dtype=bool)
        return cls(no, no, no, no, no, no)


@struct.dataclass
class GameState:
    """Everything that evolves in a PyFlags episode. Flag c belongs to colour c (0 blue, 1 red)."""

    pos: jax.Array  # (2, 2) tank centres
    heading: jax.Array  # (2,) radians in [-pi, pi)
    alive: jax.Array  # (2,) bool
    respawn_timer: jax.Array  # (2,) int32, steps left while dead
    reload: jax.Array  # (2,) int32, steps before the next shot is allowed
    ghost: jax.Array  # (2,) bool, passes through the other tank after a respawn
    velocity: jax.Array  # (2, 2) last applied (angular, linear) action
    flag_pos: jax.Array  # (2, 2)
    flag_carried: jax.Array  # (2,) bool: flag c carried by tank 1 - c
    bullet_pos: jax.Array  # (2, S, 2)
    bullet_vel: jax.Array  # (2, S, 2)
    bullet_active: jax.Array  # (2, S) bool
    next_slot: jax.Array  # (2,) int32, ring-buffer write position
    t: jax.Array  # () int32, steps taken this episode
    key: jax.Array  # PRNG key of the episode; step t draws from fold_in(key, t)
    frames: jax.Array  # (4, 34) observation frames, oldest first
    events: Events
