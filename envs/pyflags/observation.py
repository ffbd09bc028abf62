"""Blue's observation: one 34-float frame in blue's own frame of reference (layout in docs/pyflags.md)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.pyflags.config import PyFlagsConfig
from envs.pyflags.dynamics import Arena
from envs.pyflags.state import GameState

SCALE = 800.0

# Feature index -> name, the one table the docs mirror.
FRAME_LAYOUT: tuple[str, ...] = (
    *(f"obstacle{k}_{ax}" for k in range(1, 5) for ax in "xy"),
    "blue_base_x", "blue_base_y", "red_base_x", "red_base_y",
    "blue_flag_x", "blue_flag_y", "blue_flag_carried",
    "red_flag_x", "red_flag_y", "red_flag_carried",
    "red_x", "red_y", "red_cos", "red_sin", "red_alive",
    "blue_angular", "blue_linear", "blue_cos", "blue_sin", "blue_map_x", "blue_map_y", "blue_alive",
    "blue_reload", "red_reload", "blue_respawn", "red_respawn",
)


def frame(game: GameState, arena: Arena, cfg: PyFlagsConfig) -> jax.Array:
    """The current frame (34,) as seen by blue."""
    p, h = game.pos[0], game.heading[0]
    c, s = jnp.cos(h), jnp.sin(h)

    def rel(q: jax.Array) -> jax.Array:
        d = (q - p) / SCALE
        return jnp.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)

    red_alive = game.alive[1]
    dh = game.heading[1] - h
    red = jnp.where(red_alive, jnp.concatenate([rel(game.pos[1]), jnp.stack([jnp.cos(dh), jnp.sin(dh)])]), 0.0)
    f = p.dtype
    feats = [
        rel(arena.obstacle_centres).reshape(-1),
        rel(arena.base_centres).reshape(-1),
        rel(game.flag_pos[0]), game.flag_carried[0:1].astype(f),
        rel(game.flag_pos[1]), game.flag_carried[1:2].astype(f),
        red, red_alive[None].astype(f),
        game.velocity[0],
        jnp.stack([c, s]), p / SCALE, game.alive[0:1].astype(f),
        game.reload.astype(f) / max(cfg.reload_steps, 1),
        game.respawn_timer.astype(f) / cfg.respawn_max,
    ]
    return jnp.concatenate(feats)


def push_frame(frames: jax.Array, new: jax.Array) -> jax.Array:
    """Drop the oldest frame, append the newest."""
    return jnp.concatenate([frames[1:], new[None]], axis=0)
