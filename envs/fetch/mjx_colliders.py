"""Two collision routines for MJX that FetchSlide needs: cylinder-box (MJX has none) and plane-box (MJX's
ignores margins).

Cylinder-box. MJX 3.11 has no cylinder-box pair (`mujoco.mjx._src.collision_driver._COLLISION_FUNC`), and
standing in a convex prism for the puck's cylinder costs MJX's general convex routine (every face normal and
every edge pair) about half of Slide's step (docs/benchmarks.md). This routine is a separating-axis test
over the axes that can separate a box from a cylinder, with the cylinder's exact support function, and one
contact:

- the cylinder's axis (a box vertex, edge or face on a cap) and the box's three face normals (a box face on
  a cap, the side or the rim);
- the three box edges crossed with the cylinder's axis (a box edge on the side);
- for each box vertex, the horizontal direction from the axis (a vertex on the side) and the direction
  from the nearest point of the nearer rim (a vertex on the rim);
- for each box edge and each rim, their common normal, found by a sampled golden-section search along the
  edge and then made exactly perpendicular to it (an edge on the rim).

Every axis tried gives a separation no larger than the true signed distance, so the largest is the
distance (tests/test_mjx_colliders.py: to 1e-6 m against an exact minimisation, and penetrations as MuJoCo
C reads them). The contact point lies on the cylinder's supporting feature: for a normal within 0.02 rad of
flat, the middle of where the side line (or the cap) and the box overlap along the box's axes; else the
rim point; blended in between so that it moves continuously. It is then moved half the distance along the
normal, as MuJoCo places its contacts. MuJoCo C gives up to 5 contacts for this pair (its multi-contact
convex routine); turning that off changed C's Slide demonstrator success by 0.4 points (measured
with every margin still 0; docs/fetch.md).

Plane-box. MJX's routine (`plane_convex`) takes its contact corners from those that penetrate (plus a 1 mm
skin below the deepest), so a box within its margin above a plane gets one contact, where MuJoCo C's
`mjc_PlaneBox` gives each of the four corners on the plane's side of the box's centre whose distance is
within the margin. Slide's fingers keep gymnasium's 1 mm margin on the table-top plane (envs/fetch/model.py,
edit 1), so this routine gives C's four: the four lowest corners, each at its own distance (those beyond the
margin are inactive, as C drops them). Without margins it gives the same active contacts as MJX's for a box
at most half sunk.

`register()` adds both to MJX's table (the plane-box one replaces MJX's, in this process); it must run
before `mjx.put_model` meets the pairs.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

_EDGE_SAMPLES = 17
_EDGE_RIM_ITERATIONS = 12
# a normal within _FLAT rad of horizontal (or vertical) meets a side line (a cap) where it meets the box, not
# only its rim point; between _FLAT and 2 _FLAT the point moves continuously from one to the other
_FLAT = 0.02


def _unit(v: jax.Array) -> tuple[jax.Array, jax.Array]:
    """v normalised and whether it had a direction at all (a zero axis must not win the test)."""
    norm = jnp.linalg.norm(v, axis=-1, keepdims=True)
    return v / jnp.maximum(norm, 1e-12), norm[..., 0] > 1e-9


def _edge_rim_axes(radius, half_height, center, axes, half, iterations: int = _EDGE_RIM_ITERATIONS):
    """The common normal of each box edge and each rim circle (24): a golden-section search along the edge."""
    starts, dirs, lengths = [], [], []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        for sj in (-1.0, 1.0):
            for sk in (-1.0, 1.0):
                starts.append(center + sj * half[j] * axes[:, j] + sk * half[k] * axes[:, k])
                dirs.append(axes[:, i])
                lengths.append(half[i])
    mid, e, length = jnp.stack(starts), jnp.stack(dirs), jnp.stack(lengths)
    mid, e, length = (jnp.concatenate([x, x]) for x in (mid, e, length))
    cap_z = jnp.concatenate([jnp.full(12, half_height), jnp.full(12, -half_height)]).astype(center.dtype)

    def rim_point(p):
        xy, _ = _unit(p[:, :2])
        return jnp.concatenate([radius * xy, cap_z[:, None]], axis=1)

    def gap2(s):  # squared distance from the edge point at s to the rim circle
        p = mid + s[..., None] * e
        rho = jnp.linalg.norm(p[..., :2], axis=-1)
        return (rho - radius) ** 2 + (p[..., 2] - cap_z) ** 2

    grid = jnp.linspace(-1.0, 1.0, _EDGE_SAMPLES, dtype=center.dtype)[:, None] * length  # samples x edges
    s = grid[jnp.argmin(gap2(grid), axis=0), jnp.arange(24)]
    width = 2.0 * length / (_EDGE_SAMPLES - 1)
    lo, hi = jnp.maximum(s - width, -length), jnp.minimum(s + width, length)
    golden = 0.5 * (jnp.sqrt(5.0) - 1.0)
    for _ in range(iterations):  # golden-section search around the best sample
        a, b = hi - golden * (hi - lo), lo + golden * (hi - lo)
        left = gap2(a) < gap2(b)
        lo, hi = jnp.where(left, lo, a), jnp.where(left, b, hi)
    p = mid + 0.5 * (lo + hi)[:, None] * e
    gap = p - rim_point(p)
    # exactly across the edge: along it the box's support jumps from end to end, so an axis off by a
    # rounding error would lose (half the edge) x (the error) of separation; across it the loss is second order
    return _unit(gap - jnp.sum(gap * e, axis=1, keepdims=True) * e)


def cylinder_box_local(radius: jax.Array, half_height: jax.Array, center: jax.Array, axes: jax.Array,
                       half: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Signed distance, contact point and normal (cylinder to box) in the cylinder's frame.

    `center` is the box centre and `axes` its rotation (columns are the box axes), both in the frame of a
    cylinder centred at the origin along z; `half` are the box's half sizes.
    """
    corners = jnp.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], center.dtype)
    verts = center + (corners * half) @ axes.T
    z = jnp.array([0.0, 0.0, 1.0], center.dtype)
    side_dirs, side_ok = _unit(verts * jnp.array([1.0, 1.0, 0.0], center.dtype))
    rim_xy = radius * side_dirs
    rim = rim_xy + z * jnp.where(verts[:, 2:] >= 0, half_height, -half_height)
    rim_dirs, rim_ok = _unit(verts - rim)
    edge_dirs, edge_ok = _unit(jnp.cross(axes.T, z))
    edge_rim_dirs, edge_rim_ok = _edge_rim_axes(radius, half_height, center, axes, half)
    cand = jnp.concatenate([z[None], axes.T, edge_dirs, side_dirs, rim_dirs, edge_rim_dirs])
    ok = jnp.concatenate([jnp.ones(4, bool), edge_ok, side_ok, rim_ok, edge_rim_ok])
    cand = jnp.concatenate([cand, -cand])
    ok = jnp.concatenate([ok, ok])

    box_low = cand @ center - jnp.abs(cand @ axes) @ half
    cyl_high = radius * jnp.linalg.norm(cand[:, :2], axis=-1) + half_height * jnp.abs(cand[:, 2])
    sep = jnp.where(ok, box_low - cyl_high, -jnp.inf)
    best = jnp.argmax(sep)
    dist, n = sep[best], cand[best]

    n_xy = jnp.linalg.norm(n[:2])
    dir_xy = n[:2] / jnp.maximum(n_xy, 1e-12)
    cap_z = half_height * jnp.where(n[2] >= 0, 1.0, -1.0)

    def middle_in_box(p, reach):
        # box-frame middle of [-half, half] and the feature's extent, p +- reach (its support along each box axis)
        o = (p - center) @ axes
        lo, hi = jnp.maximum(-half, o - reach), jnp.minimum(half, o + reach)
        return center + jnp.clip(0.5 * (lo + hi), -half, half) @ axes.T

    side_mid = jnp.concatenate([radius * dir_xy, jnp.zeros(1, center.dtype)])
    side_z = middle_in_box(side_mid, half_height * jnp.abs(axes[2]))[2]
    side = jnp.concatenate([side_mid[:2], jnp.clip(side_z, -half_height, half_height)[None]])
    cap_centre = jnp.concatenate([jnp.zeros(2, center.dtype), cap_z[None]])
    cap_xy = middle_in_box(cap_centre, radius * jnp.linalg.norm(axes[:2], axis=0))[:2]
    cap = jnp.concatenate([cap_xy * jnp.minimum(1.0, radius / jnp.maximum(jnp.linalg.norm(cap_xy), 1e-12)),
                           cap_z[None]])
    rim = jnp.concatenate([radius * dir_xy, cap_z[None]])
    w_side = jnp.clip(2.0 - jnp.abs(n[2]) / _FLAT, 0.0, 1.0)
    w_cap = jnp.clip(2.0 - n_xy / _FLAT, 0.0, 1.0)
    point = w_side * side + w_cap * cap + (1.0 - w_side - w_cap) * rim
    return dist, point + 0.5 * dist * n, n


def _cylinder_box(cyl_pos, cyl_mat, cyl_size, box_pos, box_mat, box_size):
    from mujoco.mjx._src import math as mjx_math

    dist, pos, n = cylinder_box_local(cyl_size[0], cyl_size[1], cyl_mat.T @ (box_pos - cyl_pos),
                                      cyl_mat.T @ box_mat, box_size)
    n = cyl_mat @ n
    return dist, cyl_pos + cyl_mat @ pos, mjx_math.make_frame(n)


def cylinder_box(m, d, key, geom: jax.Array):
    """MJX collision-table entry for (cylinder, box) pairs: `geom` is (npair, 2), cylinders first."""
    del key
    g1, g2 = geom.T
    return jax.vmap(_cylinder_box)(d.geom_xpos[g1], d.geom_xmat[g1], m.geom_size[g1],
                                   d.geom_xpos[g2], d.geom_xmat[g2], m.geom_size[g2])


cylinder_box.ncon = 1


def _plane_box(plane_pos, plane_mat, box_pos, box_mat, box_size):
    from mujoco.mjx._src import math as mjx_math

    n = plane_mat[:, 2]
    corners = jnp.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], box_pos.dtype)
    verts = box_pos + (corners * box_size) @ box_mat.T
    dist = (verts - plane_pos) @ n
    low = jnp.argsort(dist)[:4]
    dist, verts = dist[low], verts[low]
    return dist, verts - 0.5 * dist[:, None] * n, jnp.broadcast_to(mjx_math.make_frame(n), (4, 3, 3))


def plane_box(m, d, key, geom: jax.Array):
    """MJX collision-table entry for (plane, box) pairs: four contacts per pair, planes first."""
    del key
    g1, g2 = geom.T
    dist, pos, frame = jax.vmap(_plane_box)(d.geom_xpos[g1], d.geom_xmat[g1], d.geom_xpos[g2], d.geom_xmat[g2],
                                            m.geom_size[g2])
    return dist.reshape(-1), pos.reshape(-1, 3), frame.reshape(-1, 3, 3)


plane_box.ncon = 4


def register() -> None:
    """Put both routines in MJX's collision table (idempotent)."""
    from mujoco.mjx._src import collision_driver
    from mujoco.mjx._src.types import GeomType

    collision_driver._COLLISION_FUNC[(GeomType.CYLINDER, GeomType.BOX)] = cylinder_box
    collision_driver._COLLISION_FUNC[(GeomType.PLANE, GeomType.BOX)] = plane_box
