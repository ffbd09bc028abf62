"""An MJX step whose equality constraints follow MuJoCo C 3.11.

MuJoCo C 3.11 sets the reference acceleration of an equality row to

    aref = -B vel - K imp pos - Jdot qvel,

the last term being the velocity-product part of the row's acceleration (J qacc + Jdot qvel), so the
constraint acts on the true acceleration of the welded frames. MJX 3.11 (`constraint.make_constraint`)
omits `Jdot qvel`. For the Fetch weld between the mocap and the gripper this term is up to 5% of aref while
the arm moves, and the grip drifted 2-6 mm from MuJoCo C in 20 env steps before any contact. Measured on
the Fetch model (states from MuJoCo C, `Jdot qvel` by central differences of `efc_J` along qvel): C's
`efc_aref` minus `-B vel - K imp pos` equals `-Jdot qvel` to 1e-7 on the six weld rows and is exactly 0
on the joint-limit and contact rows.

`step` is MJX's own forward pass and Euler integrator with one addition after `fwd_position`: `Jdot qvel`
for the connect and weld rows. For a weld between two bodies whose chains to the world have only hinge
and slide joints (the Fetch mocap weld), the row is the derivative of the weld residual r(q), so along the
straight path q + eps qvel, Jdot qvel = d^2 r / d eps^2 at 0: two nested `jax.jvp`s of a forward
kinematics of just those chains (a `lax.scan` over the gripper chain's 11 joints). Any other equality
falls back to a `jax.jvp` of MJX's own row Jacobian along q (+) eps qvel through MJX's full kinematics
(exact as well, but it doubled the step's compile time: 88 s against 37 s at batch 64; the chain scan
costs about +11 s of compile and -8% steps/s, docs/benchmarks.md). With it MJX follows MuJoCo C to 1e-15 m over 20
env steps in float64 (tests/test_mjx_step.py; as the envs run on CPU, float64 physics and a float32 state
between steps, the same float32 grip: tests/test_fetch_parity.py), and to 1e-6 m in float32 physics where no
joint stop flickers (a finger resting on its stop: up to 0.1 mm; docs/fetch.md).

Uses MJX internals (`mujoco.mjx._src`), which is why mujoco-mjx is pinned to 3.11.0.
"""

from __future__ import annotations

import contextlib
import io

import jax
import jax.numpy as jnp
import mujoco
import numpy as np

with contextlib.redirect_stdout(io.StringIO()):  # "Failed to import warp" on CPU
    from mujoco.mjx._src import collision_driver, constraint, forward, math, sensor, smooth, solver
    from mujoco.mjx._src.types import DisableBit, EqType, IntegratorType

_SUPPORTED_EQ = {int(EqType.CONNECT), int(EqType.WELD)}


def check_model(model: mujoco.MjModel) -> None:
    """Raise ValueError for what `step` does not handle (other equalities, other integrators)."""
    if model.opt.integrator != int(IntegratorType.EULER):
        raise ValueError(f"mjx_step supports the Euler integrator only, got integrator {model.opt.integrator}")
    other = sorted(set(int(t) for t in model.eq_type) - _SUPPORTED_EQ)
    if other:
        raise ValueError(f"mjx_step corrects connect and weld equalities only; the model has eq types {other}")


def _equality_jacobian(mx, d) -> jax.Array | None:
    """MJX's rows of the connect and weld equalities, in `efc_J` order (connect first), or None."""
    parts = [efc.J for efc in (constraint._efc_equality_connect(mx, d), constraint._efc_equality_weld(mx, d))
             if efc is not None]
    return jnp.concatenate(parts) if parts else None


class WeldChains:
    """Static description of body-body welds whose two bodies hang from the world by hinge/slide joints
    (or are mocap bodies): enough to recompute the weld residual from qpos alone."""

    def __init__(self, model: mujoco.MjModel):
        self.welds = []
        for i in range(model.neq):
            self.welds.append((self._chain(model, int(model.eq_obj1id[i])), self._chain(model, int(model.eq_obj2id[i])),
                               np.asarray(model.eq_data[i, :11], np.float64)))

    @staticmethod
    def applies(model: mujoco.MjModel) -> bool:
        """True when every equality is a body-body weld and every joint on the way to the world is a hinge
        or slide (mocap bodies pose themselves): then the chain path is exact."""
        if model.neq == 0 or any(int(t) != int(EqType.WELD) for t in model.eq_type):
            return False
        if any(int(t) != int(mujoco.mjtObj.mjOBJ_BODY) for t in model.eq_objtype):
            return False
        for body in list(model.eq_obj1id) + list(model.eq_obj2id):
            b = int(body)
            while b > 0:
                if model.body_mocapid[b] < 0:
                    joints = range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
                    if any(model.jnt_type[j] not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)
                           for j in joints):
                        return False
                b = int(model.body_parentid[b])
        return True

    @staticmethod
    def _chain(model: mujoco.MjModel, body: int) -> tuple[int, dict | None]:
        """(mocap id of the chain's first body or -1, per-joint arrays from the world to `body`).

        One row per joint (a body without joints gets one row with no joint): the body's offset (on the
        body's first row only), hinge and slide flags, qpos/dof address, axis, anchor, qpos0; None when
        the chain is a lone mocap body."""
        bodies = []
        b = body
        while b > 0:
            bodies.append(b)
            b = int(model.body_parentid[b])
        bodies = bodies[::-1]
        mocap = int(model.body_mocapid[bodies[0]])
        if mocap >= 0:
            bodies = bodies[1:]
        rows = []
        for b in bodies:
            joints = list(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])) or [None]
            for k, j in enumerate(joints):
                offset = (model.body_pos[b], model.body_quat[b]) if k == 0 else (np.zeros(3), np.array([1.0, 0, 0, 0]))
                if j is None:
                    rows.append((*offset, 0.0, 0.0, 0, 0, np.zeros(3), np.zeros(3), 0.0))
                else:
                    adr = int(model.jnt_qposadr[j])
                    rows.append((*offset, float(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE),
                                 float(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE), adr, int(model.jnt_dofadr[j]),
                                 model.jnt_axis[j], model.jnt_pos[j], float(model.qpos0[adr])))
        if not rows:
            return mocap, None
        names = ("bpos", "bquat", "hinge", "slide", "adr", "dof", "axis", "jpos", "q0")
        return mocap, {n: np.array([r[i] for r in rows]) for i, n in enumerate(names)}

    @staticmethod
    def _pose(chain: tuple, qpos: jax.Array, qvel: jax.Array, eps: jax.Array, mocap_pos: jax.Array,
              mocap_quat: jax.Array):
        """MuJoCo's kinematics along one chain at qpos + eps qvel (a `lax.scan` over its joints, so the
        traced program stays small under two nested jvps): (xpos, xquat) of its last body."""
        mocap, rows = chain
        dtype = qpos.dtype
        if mocap >= 0:
            pos, quat = mocap_pos[mocap].astype(dtype), mocap_quat[mocap].astype(dtype)
        else:
            pos, quat = jnp.zeros(3, dtype), jnp.array([1.0, 0.0, 0.0, 0.0], dtype)
        if rows is None:
            return pos, quat

        def one_joint(carry, r):
            pos, quat = carry
            pos = pos + math.rotate(r["bpos"], quat)
            quat = math.quat_mul(quat, r["bquat"])
            value = qpos[r["adr"]] + eps * qvel[r["dof"]] - r["q0"]
            turned = math.quat_mul(quat, math.axis_angle_to_quat(r["axis"], r["hinge"] * value))
            # hinge: rotate about the anchor pos + R jpos; slide: move along the axis
            pos = pos + math.rotate(r["jpos"], quat) - math.rotate(r["jpos"], turned) \
                + r["slide"] * value * math.rotate(r["axis"], quat)
            return (pos, turned), None

        xs = {n: jnp.asarray(a, jnp.int32 if n in ("adr", "dof") else dtype) for n, a in rows.items()}
        (pos, quat), _ = jax.lax.scan(one_joint, (pos, quat), xs)
        return pos, math.normalize(quat)

    def residual(self, qpos: jax.Array, mocap_pos: jax.Array, mocap_quat: jax.Array,
                 qvel: jax.Array | None = None, eps: jax.Array | float = 0.0) -> jax.Array:
        """MJX's weld efc_pos rows (`constraint._efc_equality_weld`, body objects) at qpos + eps qvel."""
        qvel = jnp.zeros(1, qpos.dtype) if qvel is None else qvel
        rows = []
        for chain1, chain2, data in self.welds:
            p1, q1 = self._pose(chain1, qpos, qvel, eps, mocap_pos, mocap_quat)
            p2, q2 = self._pose(chain2, qpos, qvel, eps, mocap_pos, mocap_quat)
            data = jnp.asarray(data, qpos.dtype)
            anchor1, anchor2, relpose, torquescale = data[0:3], data[3:6], data[6:10], data[10]
            cpos = (math.rotate(anchor2, q1) + p1) - (math.rotate(anchor1, q2) + p2)
            crot = math.quat_mul(math.quat_inv(q2), math.quat_mul(q1, relpose))[1:]
            rows.append(jnp.concatenate([cpos, crot * torquescale]))
        return jnp.concatenate(rows)

    def velocity_product(self, d) -> jax.Array:
        """Jdot qvel = d^2/deps^2 r(qpos + eps qvel) at 0 (exact for hinge/slide chains)."""
        r = lambda eps: self.residual(d.qpos, d.mocap_pos, d.mocap_quat, d.qvel, eps)  # noqa: E731
        dr = lambda eps: jax.jvp(r, (eps,), (jnp.ones_like(eps),))[1]  # noqa: E731
        zero = jnp.zeros((), d.qpos.dtype)
        return jax.jvp(dr, (zero,), (jnp.ones_like(zero),))[1]


def equality_velocity_product(mx, d, chains: WeldChains | None = None) -> jax.Array | None:
    """Jdot qvel of the connect and weld rows at (qpos, qvel) of `d`, or None without such rows.
    With `chains` (the model's welds, `WeldChains.applies`), through their own small kinematics."""
    if mx.opt.disableflags & DisableBit.EQUALITY or mx.opt.disableflags & DisableBit.CONSTRAINT:
        return None
    if chains is not None:
        return chains.velocity_product(d) * d.eq_active.repeat(6).astype(d.qpos.dtype)

    def rows_times_qvel(eps):
        qpos = forward._integrate_pos(mx.jnt_type, d.qpos, d.qvel, eps)
        moved = smooth.com_pos(mx, smooth.kinematics(mx, d.replace(qpos=qpos)))
        jac = _equality_jacobian(mx, moved)
        return None if jac is None else jac @ d.qvel

    if _equality_jacobian(mx, d) is None:
        return None
    zero = jnp.zeros((), d.qpos.dtype)
    return jax.jvp(rows_times_qvel, (zero,), (jnp.ones_like(zero),))[1]


def kinematics(mx, d):
    """The start of MJX's position stage (body, joint and site poses; subtree COMs and cdof)."""
    return smooth.com_pos(mx, smooth.kinematics(mx, d))


def _position_after_kinematics(mx, d):
    """The rest of MJX 3.11's `forward.fwd_position`, in its order, after `kinematics`."""
    d = smooth.camlight(mx, d)
    d = smooth.tendon(mx, d)
    d = smooth.crb(mx, d)
    d = smooth.tendon_armature(mx, d)
    d = smooth.factor_m(mx, d)
    d = collision_driver.collision(mx, d)
    d = constraint.make_constraint(mx, d)
    return smooth.transmission(mx, d)


def fwd_position(mx, d, chains: WeldChains | None = None, kinematics_done: bool = False):
    """MJX's position stage, with C's -Jdot qvel added to the equality rows' reference acceleration
    (`kinematics_done`: `d` already holds `kinematics` of its qpos, which is then not computed again)."""
    d = _position_after_kinematics(mx, d) if kinematics_done else forward.fwd_position(mx, d)
    jdot_qvel = equality_velocity_product(mx, d, chains)
    if jdot_qvel is None:
        return d
    aref = d._impl.efc_aref.at[: jdot_qvel.shape[0]].add(-jdot_qvel)
    return d.tree_replace({"_impl.efc_aref": aref})


def make_step(model: mujoco.MjModel):
    """`step(mx, d)` for this model: the chain path when `WeldChains.applies`, else the general one."""
    check_model(model)
    chains = WeldChains(model) if WeldChains.applies(model) else None
    return lambda mx, d, kinematics_done=False: step(mx, d, chains, kinematics_done)


def step(mx, d, chains: WeldChains | None = None, kinematics_done: bool = False):
    """One MJX step (forward + Euler) with equality constraints as in MuJoCo C 3.11 (`kinematics_done`:
    see `fwd_position`)."""
    d = fwd_position(mx, d, chains, kinematics_done)
    d = sensor.sensor_pos(mx, d)
    d = forward.fwd_velocity(mx, d)
    d = sensor.sensor_vel(mx, d)
    d = forward.fwd_actuation(mx, d)
    d = forward.fwd_acceleration(mx, d)
    if d._impl.efc_J.size == 0:
        d = d.replace(qacc=d.qacc_smooth)
    else:
        d = solver.solve(mx, d)
        d = sensor.sensor_acc(mx, d)
    return forward.euler(mx, d)


def efc_rows(model: mujoco.MjModel) -> int:
    """Number of connect + weld rows (3 and 6 each): the rows `step` corrects, first in efc order."""
    types = [int(t) for t in model.eq_type]
    return 3 * types.count(int(EqType.CONNECT)) + 6 * types.count(int(EqType.WELD))
