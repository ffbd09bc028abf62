"""envs/fetch/mjx_colliders.py against exact geometry and MuJoCo C: cylinder-box and plane-box contacts.

References: for separated pairs, the exact distance is the minimum of the cylinder's signed distance
function over the box (a convex problem: scipy from several starts); for penetrating pairs, MuJoCo C's own
cylinder-box contact (its convex routine, the penetration depth along the normal that separates fastest).
Geometry: Slide's finger box against its puck, boxes upright (as the fingers are), slightly tilted, or
turned anyhow.
"""

from __future__ import annotations

import numpy as np
import pytest

import envs.fetch  # noqa: F401
import jax
import jax.numpy as jnp
import mujoco
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from envs.fetch.mjx_colliders import cylinder_box_local

RADIUS, HALF_HEIGHT = 0.025, 0.02  # Slide's puck
FINGER = np.array([0.0385, 0.007, 0.0135])  # Slide's finger box (half sizes)
TILTS = {"upright": 0.0, "tilted": 0.02, "any": 3.0}


def _poses(n: int, tilt: float, seed: int, spread=(0.06, 0.06, 0.05)):
    rng = np.random.default_rng(seed)
    rot = Rotation.from_rotvec(rng.normal(size=(n, 3)) * tilt).as_matrix()
    return rng.uniform(-np.array(spread), np.array(spread), (n, 3)), rot


def _ours(centers, rots, dtype=jnp.float64):
    with jax.enable_x64(dtype == jnp.float64):
        f = jax.jit(jax.vmap(cylinder_box_local, in_axes=(None, None, 0, 0, None)))
        out = f(jnp.asarray(RADIUS, dtype), jnp.asarray(HALF_HEIGHT, dtype), jnp.asarray(centers, dtype),
                jnp.asarray(rots, dtype), jnp.asarray(FINGER, dtype))
        return tuple(np.asarray(x, np.float64) for x in out)


def _cylinder_sdf(p):
    a0, a1 = np.hypot(p[0], p[1]) - RADIUS, abs(p[2]) - HALF_HEIGHT
    return min(max(a0, a1), 0.0) + np.hypot(max(a0, 0.0), max(a1, 0.0))


def _cylinder_sdf_and_gradient(p):
    """_cylinder_sdf and its gradient in p (outside the cylinder, the unit vector away from its nearest point)."""
    rxy = np.hypot(p[0], p[1])
    a0, a1 = rxy - RADIUS, abs(p[2]) - HALF_HEIGHT
    g0 = np.array([p[0] / rxy, p[1] / rxy, 0.0]) if rxy > 0 else np.zeros(3)
    g1 = np.array([0.0, 0.0, np.sign(p[2])])
    e0, e1 = max(a0, 0.0), max(a1, 0.0)
    outside = np.hypot(e0, e1)
    if outside > 0:
        return outside, (e0 * g0 + e1 * g1) / outside
    return max(a0, a1), (g0 if a0 >= a1 else g1)


def _exact_distance(center, rot, rng) -> float:
    """The minimum of the SDF over the box (u in [-1, 1]^3 scales its half sizes), with the SDF's analytic
    gradient: scipy's finite differences took about 3x as long (docs/benchmarks.md, fourth session of 2026-12-25)."""
    def sdf(u):
        value, grad = _cylinder_sdf_and_gradient(center + rot @ (u * FINGER))
        return value, FINGER * (rot.T @ grad)

    fits = [minimize(sdf, x0, jac=True, bounds=[(-1, 1)] * 3, method="L-BFGS-B",
                     options=dict(ftol=1e-15, gtol=1e-12)) for x0 in rng.uniform(-1, 1, (4, 3))]
    return min(f.fun for f in fits)


@pytest.mark.parametrize("pose", list(TILTS))
def test_distance_is_exact_for_separated_pairs(pose):
    """Every axis tried bounds the distance from below; the largest equals it (edge-rim pairs by a search)."""
    centers, rots = _poses(240, TILTS[pose], seed=1)
    rng = np.random.default_rng(0)
    exact = np.array([_exact_distance(c, r, rng) for c, r in zip(centers, rots)])
    dist, pos, normal = _ours(centers, rots)
    near = (exact > 0) & (exact < 0.01)
    assert near.sum() > 40
    gap = exact[near] - dist[near]
    assert gap.min() > -1e-12  # never more than the true distance
    # where a box edge meets the rim, a sampled golden-section search finds the axis: measured 7.5e-8 m at
    # most for tilted boxes, 2.5e-10 m for boxes turned anyhow, 1e-17 m for upright ones
    assert np.median(gap) < 1e-9 and gap.max() < 1e-6
    assert np.allclose(np.linalg.norm(normal, axis=1), 1.0)
    # the contact point lies half the distance from the cylinder's surface (MuJoCo's convention)
    surface = pos[near] - 0.5 * dist[near, None] * normal[near]
    assert np.abs([_cylinder_sdf(p) for p in surface]).max() < 1e-9


def _c_contacts(centers, rots):
    xml = f"""<mujoco><option><flag gravity="disable"/></option><worldbody>
      <body><freejoint/><geom type="cylinder" size="{RADIUS} {HALF_HEIGHT}"/></body>
      <body pos="0.2 0 0"><freejoint/><geom type="box" size="{' '.join(map(str, FINGER))}"/></body>
    </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    out = []
    for c, r in zip(centers, rots):
        d.qpos[:] = np.r_[0, 0, 0, 1, 0, 0, 0, c, Rotation.from_matrix(r).as_quat(scalar_first=True)]
        mujoco.mj_forward(m, d)
        if d.ncon == 0:
            out.append(None)
            continue
        k = int(np.argmin([d.contact[i].dist for i in range(d.ncon)]))
        sign = 1.0 if d.contact[k].geom1 == 0 else -1.0
        out.append((d.contact[k].dist, sign * d.contact[k].frame[:3].copy()))
    return out


@pytest.mark.parametrize("pose", list(TILTS))
def test_penetration_matches_mujoco_c(pose):
    """Shallow penetrations (under 2 mm, what a soft contact reaches) read as MuJoCo C reads them."""
    centers, rots = _poses(3000, TILTS[pose], seed=2, spread=(0.07, 0.07, 0.04))
    c = _c_contacts(centers, rots)
    keep = np.array([x is not None and -0.002 < x[0] < 0 for x in c])
    assert keep.sum() > 100
    c_dist = np.array([x[0] for x, k in zip(c, keep) if k])
    c_normal = np.array([x[1] for x, k in zip(c, keep) if k])
    dist, _, normal = _ours(centers[keep], rots[keep])
    err = np.abs(dist - c_dist)
    # C's convex routine stops at its tolerance, and its multi-contact normals are turned by about 1e-3
    assert np.median(err) < 1e-6 and np.percentile(err, 90) < 5e-6
    assert np.median(np.linalg.norm(normal - c_normal, axis=1)) < 1e-3


def test_float32_follows_float64():
    """The env runs in float32: the same routine, rounded, not another answer."""
    centers, rots = _poses(400, 0.02, seed=3)
    d64, p64, n64 = _ours(centers, rots)
    d32, p32, n32 = _ours(centers, rots, jnp.float32)
    near = np.abs(d64) < 0.01
    assert np.abs(d32 - d64)[near].max() < 1e-6  # measured 9.8e-8 m
    # the point moves with the normal where a box edge on the rim sets it (an ill-conditioned search):
    # measured median 2.4e-9 m, 99th percentile 3.4e-5 m, max 2.6e-4 m
    moved = np.linalg.norm(p32 - p64, axis=1)[near]
    assert np.median(moved) < 1e-7 and np.percentile(moved, 99) < 1e-4 and moved.max() < 1e-3


@pytest.mark.parametrize("pose", list(TILTS))
def test_contact_point_lies_where_the_shapes_overlap(pose):
    """The point on the cylinder's surface lies in the box (grown by the depth) for most shallow overlaps."""
    centers, rots = _poses(4000, TILTS[pose], seed=5, spread=(0.07, 0.07, 0.04))
    dist, pos, normal = _ours(centers, rots)
    pen = (dist < 0) & (dist > -0.002)
    on_cylinder = pos - 0.5 * dist[:, None] * normal
    local = np.einsum("nij,ni->nj", rots, on_cylinder - centers)
    excess = (np.max(np.abs(local) - FINGER, axis=1) + dist)[pen]
    # measured outside by more than 1e-9 m: upright 2 of 187 (0.57 mm at most), tilted 10 of 175 (1.1 mm),
    # turned anyhow 36 of 147 (5.9 mm: the rim point where a box face's edge, not the face, meets the rim)
    assert pen.sum() > 100
    assert np.mean(excess > 1e-9) < (0.3 if pose == "any" else 0.08)
    assert excess.max() < (0.01 if pose == "any" else 0.002)


def test_plane_box_gives_mujoco_c_corners_within_the_margin():
    """A finger box hovering within its 1 mm margin over a plane, or sunk into it: MuJoCo C's contacts
    (each corner within the margin) and ours, distance by distance; MJX's own routine gives one contact."""
    from mujoco import mjx
    from mujoco.mjx._src import collision_driver

    from envs.fetch import mjx_colliders

    xml = f"""<mujoco><worldbody><geom type="plane" size="1 1 0.05"/>
      <body><freejoint/><geom type="box" size="{' '.join(map(str, FINGER))}" margin="0.001"/></body>
    </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mjx_colliders.register()
    mx = mjx.put_model(m)
    collide = jax.jit(lambda x: mjx.collision(mx, mjx.kinematics(mx, x)))
    centers, rots = _poses(40, 0.02, seed=4)
    gaps = np.linspace(-0.0005, 0.0009, 40)
    for c, r, gap in zip(centers, rots, gaps):
        quat = Rotation.from_matrix(r).as_quat(scalar_first=True)
        d.qpos[:] = np.r_[c[:2], np.abs(r[2]) @ FINGER + gap, quat]
        mujoco.mj_forward(m, d)
        theirs = np.sort([d.contact[i].dist for i in range(d.ncon)])
        ours = np.sort(np.asarray(collide(mjx.put_data(m, d))._impl.contact.dist))
        ours = ours[ours < 0.001]  # beyond the margin: inactive, C does not list them
        np.testing.assert_allclose(ours, theirs, atol=1e-6)
    assert collision_driver._COLLISION_FUNC[(mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_BOX)] is (
        mjx_colliders.plane_box)
    # why: MJX's own routine, for the box flat and 0.5 mm above the plane, keeps one of C's four corners
    from mujoco.mjx._src.collision_convex import plane_convex
    from mujoco.mjx._src.collision_types import FunctionKey

    d.qpos[:] = np.r_[0.0, 0.0, FINGER[2] + 0.0005, 1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(m, d)
    dx = jax.jit(lambda x: mjx.kinematics(mx, x))(mjx.put_data(m, d))
    key = FunctionKey(types=(mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_BOX), data_ids=(-1, -1), condim=3)
    theirs = np.asarray(plane_convex(mx, dx, key, np.array([[0, 1]]))[0])
    assert d.ncon == 4 and np.sum(theirs < 0.001) == 1


def test_registered_in_mjx_for_slide():
    """Slide's model (a true cylinder puck) goes through mjx.put_model, and MJX's finger-puck contact is C's."""
    from mujoco import mjx

    from envs.fetch import mjx_colliders
    from envs.fetch.model import build_model

    model = build_model("slide")
    puck = model.geom("object0").id
    assert model.geom_type[puck] == mujoco.mjtGeom.mjGEOM_CYLINDER
    mjx_colliders.register()
    mx = mjx.put_model(model)
    d = mujoco.MjData(model)
    mujoco.mj_resetData(model, d)
    finger = model.geom("robot0:r_gripper_finger_link").id
    # put the puck against the right finger: 1 mm into it along the finger's local y axis
    mujoco.mj_forward(model, d)
    x, rot = d.geom_xpos[finger], d.geom_xmat[finger].reshape(3, 3)
    qadr = model.jnt_qposadr[model.joint("object0:joint").id]
    d.qpos[qadr:qadr + 3] = x + rot[:, 1] * (model.geom_size[finger][1] + RADIUS - 0.001)
    d.qpos[qadr + 3:qadr + 7] = Rotation.from_matrix(rot).as_quat(scalar_first=True)
    mujoco.mj_forward(model, d)
    c = [d.contact[i] for i in range(d.ncon) if {d.contact[i].geom1, d.contact[i].geom2} == {puck, finger}]
    assert c, "MuJoCo C sees the contact"
    dx = jax.jit(lambda m, x: mjx.collision(m, mjx.kinematics(m, x)))(mx, mjx.put_data(model, d))
    geoms = np.asarray(dx._impl.contact.geom)
    row = [i for i, g in enumerate(geoms) if set(g) == {puck, finger}]
    assert len(row) == 1
    np.testing.assert_allclose(float(dx._impl.contact.dist[row[0]]), min(x.dist for x in c), atol=2e-6)
