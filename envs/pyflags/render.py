"""Rendering: `render(game, arena) -> uint8 RGB` in pure JAX (jit/vmap-able), and a video writer."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from envs.pyflags.config import FLAG_SIZE, MUZZLE_OFFSET, TANK_RADIUS
from envs.pyflags.dynamics import Arena
from envs.pyflags.state import GameState
from envs.video import write_video  # noqa: F401  (re-exported: envs.pyflags.render.write_video)

GRASS = (96, 150, 72)
OBSTACLE = (110, 110, 110)
BASE = ((150, 180, 235), (235, 160, 150))
TEAM = ((30, 70, 210), (200, 40, 40))
FLAG = ((20, 40, 140), (140, 20, 20))
BULLET = (250, 230, 60)
BARREL = (25, 25, 25)


def _paint(img: jax.Array, mask: jax.Array, colour: Sequence[int]) -> jax.Array:
    return jnp.where(mask[..., None], jnp.asarray(colour, jnp.uint8), img)


def render(game: GameState, arena: Arena, size: int = 400) -> jax.Array:
    """Top view of the arena as a (size, size, 3) uint8 image: bases, obstacles, flags, tanks, bullets."""
    f = arena.size.dtype
    ys, xs = jnp.meshgrid(jnp.arange(size, dtype=f), jnp.arange(size, dtype=f), indexing="ij")
    scale = arena.size / size
    px = jnp.stack([(xs + 0.5) * scale[0], (ys + 0.5) * scale[1]], axis=-1)  # (H, W, 2) map coords

    def in_box(lo: jax.Array, hi: jax.Array) -> jax.Array:
        return jnp.all((px >= lo) & (px <= hi), axis=-1)

    def in_disc(c: jax.Array, r: float) -> jax.Array:
        return jnp.sum((px - c) ** 2, axis=-1) <= r * r

    img = jnp.broadcast_to(jnp.asarray(GRASS, jnp.uint8), (size, size, 3))
    for k in range(2):
        img = _paint(img, in_box(arena.base_lo[k], arena.base_hi[k]), BASE[k])
    for k in range(arena.obstacle_lo.shape[0]):
        img = _paint(img, in_box(arena.obstacle_lo[k], arena.obstacle_hi[k]), OBSTACLE)
    for k in range(2):
        body = in_disc(game.pos[k], TANK_RADIUS) & game.alive[k]
        img = _paint(img, body, TEAM[k])
        # Barrel: pixels close to the segment centre -> muzzle.
        d = jnp.stack([jnp.cos(game.heading[k]), jnp.sin(game.heading[k])])
        rel = px - game.pos[k]
        along = jnp.clip(rel @ d, 0.0, MUZZLE_OFFSET)
        barrel = jnp.sum((rel - along[..., None] * d) ** 2, axis=-1) <= 16.0
        img = _paint(img, barrel & game.alive[k], BARREL)
    half = 0.5 * FLAG_SIZE
    for c in range(2):
        img = _paint(img, in_box(game.flag_pos[c] - half, game.flag_pos[c] + half), FLAG[c])
    bullets = game.bullet_pos.reshape(-1, 2)
    active = game.bullet_active.reshape(-1)
    near = jnp.sum((px[:, :, None, :] - bullets) ** 2, axis=-1) <= 16.0
    img = _paint(img, jnp.any(near & active, axis=-1), BULLET)
    return img


def save_rollout_video(games: GameState, arena: Arena, path: str | Path, frame_skip: int = 4, size: int = 400,
                       fps: int = 30) -> Path:
    """Render every `frame_skip`-th state of a rollout (GameState stacked over time) and write the video."""
    every = jax.tree.map(lambda x: x[::frame_skip], games)
    frames = jax.jit(jax.vmap(lambda g: render(g, arena, size)))(every)
    return write_video(np.asarray(frames), path, fps=fps)
