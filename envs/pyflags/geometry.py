"""Closed-form 2D geometry for the PyFlags simulator: circles, axis-aligned boxes, swept segments.

Pure jnp functions that broadcast over leading axes; the reference env answers the same questions
with pymunk, and the parity tests hold the two to the same results.
"""

from __future__ import annotations

import jax.numpy as jnp

INF = jnp.inf


def push_circle_out_of_box(centre: jnp.ndarray, radius: float, lo: jnp.ndarray, hi: jnp.ndarray) -> jnp.ndarray:
    """Minimum translation of a circle out of the box [lo, hi]; unchanged if they do not overlap.

    centre: (..., 2); lo, hi: (2,). A centre on or inside the box leaves through the nearest face.
    """
    closest = jnp.clip(centre, lo, hi)
    delta = centre - closest
    dist2 = jnp.sum(delta * delta, axis=-1, keepdims=True)
    inside = dist2 == 0.0
    dist = jnp.sqrt(jnp.where(inside, 1.0, dist2))
    outside_fix = closest + delta / dist * radius
    outside_new = jnp.where(dist < radius, outside_fix, centre)

    # Centre inside: distances to the faces -x, +x, -y, +y.
    gaps = jnp.stack(
        [centre[..., 0] - lo[0], hi[0] - centre[..., 0], centre[..., 1] - lo[1], hi[1] - centre[..., 1]], axis=-1
    )
    face = jnp.argmin(gaps, axis=-1)
    x_new = jnp.where(face == 0, lo[0] - radius, jnp.where(face == 1, hi[0] + radius, centre[..., 0]))
    y_new = jnp.where(face == 2, lo[1] - radius, jnp.where(face == 3, hi[1] + radius, centre[..., 1]))
    inside_new = jnp.stack([x_new, y_new], axis=-1)
    return jnp.where(inside, inside_new, outside_new)


def circle_overlaps_box(centre: jnp.ndarray, radius: float, lo: jnp.ndarray, hi: jnp.ndarray) -> jnp.ndarray:
    """True where the circle and the box overlap (closest-point distance strictly below the radius)."""
    delta = centre - jnp.clip(centre, lo, hi)
    return jnp.sum(delta * delta, axis=-1) < radius * radius


def segment_box_alpha(sx, sy, vx, vy, lo: tuple[float, float], hi: tuple[float, float]) -> jnp.ndarray:
    """Fraction in [0, 1] along (sx, sy) -> (sx + vx, sy + vy) where the segment first meets the box, else inf.

    Slab test on separate x/y arrays (any common shape) against a box with Python-float bounds, so XLA
    fuses the whole test into one elementwise loop. A start inside the box gives 0.
    """
    near, far = [], []
    for s0, v, l, h in ((sx, vx, lo[0], hi[0]), (sy, vy, lo[1], hi[1])):
        moving = v != 0.0
        inv = 1.0 / jnp.where(moving, v, 1.0)
        t1, t2 = (l - s0) * inv, (h - s0) * inv
        within = (s0 >= l) & (s0 <= h)
        near.append(jnp.where(moving, jnp.minimum(t1, t2), jnp.where(within, -INF, INF)))
        far.append(jnp.where(moving, jnp.maximum(t1, t2), jnp.where(within, INF, -INF)))
    alpha = jnp.maximum(jnp.maximum(near[0], near[1]), 0.0)
    hit = (jnp.minimum(far[0], far[1]) >= alpha) & (alpha <= 1.0)
    return jnp.where(hit, alpha, INF)


def segment_circle_alpha(sx, sy, vx, vy, cx, cy, radius: float) -> jnp.ndarray:
    """Fraction in [0, 1] along (sx, sy) -> (sx + vx, sy + vy) where the segment first meets the circle.

    inf when it does not; a start inside the circle gives 0. Separate x/y arrays that broadcast.
    """
    rx, ry = sx - cx, sy - cy
    a = vx * vx + vy * vy
    b = vx * rx + vy * ry
    c = rx * rx + ry * ry - radius * radius
    disc = b * b - a * c
    safe_a = jnp.where(a > 0.0, a, 1.0)
    s = (-b - jnp.sqrt(jnp.maximum(disc, 0.0))) / safe_a
    crossing = (a > 0.0) & (disc >= 0.0) & (s >= 0.0) & (s <= 1.0)
    return jnp.where(c < 0.0, 0.0, jnp.where(crossing, s, INF))
