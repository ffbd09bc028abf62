"""envs.fetch.mjx_step: MJX with MuJoCo C 3.11's equality reference acceleration (-Jdot qvel).

Both tests run in float64 (`jax.enable_x64`), where the two engines can agree to rounding: the Fetch envs
themselves run float32, and tests/test_fetch_parity.py checks the backends there.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import envs.fetch  # noqa: F401  (sets the XLA flag before JAX starts)
import jax
import jax.numpy as jnp
import mujoco

import fetch_support as fs
from envs.fetch import mjx_step
from envs.fetch.env import GRIPPER_QUAT_DELTA, MOCAP_STEP
from envs.fetch.model import build_model
from envs.fetch.physics import GRIP_SITE, GRIPPER_BODY

TASK = "pick-and-place"


def _moving_c_state(model: mujoco.MjModel, seed: int) -> mujoco.MjData:
    """A MuJoCo C state with the arm moving (random joint velocities) and the mocap off the gripper."""
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    gripper = model.body(GRIPPER_BODY).id
    rng = np.random.default_rng(seed)
    d.mocap_pos[0] = d.xpos[gripper] + rng.normal(0, 0.01, 3)
    d.mocap_quat[0] = d.xquat[gripper]
    d.qvel[:] = rng.normal(0, 0.2, model.nv)
    mujoco.mj_forward(model, d)
    return d


def test_mujoco_c_reference_acceleration_has_the_velocity_product_term():
    """What envs.fetch.mjx_step adds: C's efc_aref = -B vel - K imp pos - Jdot qvel on the weld rows
    (Jdot qvel by central differences of efc_J along qvel); plain MJX computes the first two terms only."""
    from mujoco import mjx

    model = build_model(TASK)
    rows = mjx_step.efc_rows(model)
    assert rows == 6  # the one mocap weld
    assert mjx_step.WeldChains.applies(model)
    chains = mjx_step.WeldChains(model)
    for seed in range(3):
        c = _moving_c_state(model, seed)
        k, b, imp = c.efc_KBIP.reshape(-1, 4)[:rows, :3].T
        without = -b * c.efc_vel[:rows] - k * imp * (c.efc_pos[:rows] - c.efc_margin[:rows])
        jdot_qvel = (_weld_jacobian(model, c, 1e-6) - _weld_jacobian(model, c, -1e-6)) / 2e-6 @ c.qvel
        np.testing.assert_allclose(c.efc_aref[:rows], without - jdot_qvel, rtol=0, atol=1e-6)
        assert np.abs(jdot_qvel).max() > 1e-2
        # mjx_step's own chain kinematics: C's residual, and the same Jdot qvel (exact, by jvp)
        with jax.enable_x64(True):
            q, v = jnp.asarray(c.qpos), jnp.asarray(c.qvel)
            mp, mq = jnp.asarray(c.mocap_pos), jnp.asarray(c.mocap_quat)
            np.testing.assert_allclose(np.asarray(chains.residual(q, mp, mq)), c.efc_pos[:rows], rtol=0, atol=1e-12)
            r = lambda eps: chains.residual(q, mp, mq, v, eps)  # noqa: E731
            dr = lambda eps: jax.jvp(r, (eps,), (1.0,))[1]  # noqa: E731
            np.testing.assert_allclose(np.asarray(jax.jvp(dr, (0.0,), (1.0,))[1]), jdot_qvel, rtol=0, atol=1e-6)
            if seed == 0:  # the general path (jvp through MJX's full kinematics), used for other equalities
                general = jax.jit(functools.partial(mjx_step.equality_velocity_product, chains=None))(
                    mjx.put_model(model), mjx.put_data(model, c))  # jit: 19 s, against 38 s op by op
                np.testing.assert_allclose(np.asarray(general), jdot_qvel, rtol=0, atol=1e-6)


def _weld_jacobian(model: mujoco.MjModel, c: mujoco.MjData, eps: float) -> np.ndarray:
    """The weld rows of efc_J at qpos (+) eps qvel."""
    d = mujoco.MjData(model)
    d.qpos[:] = c.qpos
    mujoco.mj_integratePos(model, d.qpos, c.qvel, eps)
    d.mocap_pos[:], d.mocap_quat[:] = c.mocap_pos, c.mocap_quat
    mujoco.mj_forward(model, d)
    jac = np.zeros((d.nefc, model.nv))
    if mujoco.mj_isSparse(model):
        mujoco.mju_sparse2dense(jac, d.efc_J, d.efc_J_rownnz, d.efc_J_rowadr, d.efc_J_colind)
    else:
        jac[:] = d.efc_J.reshape(d.nefc, model.nv)
    return jac[:6]


@pytest.mark.parametrize("task", ["pick-and-place", "slide"])
def test_mjx_physics_follows_mujoco_c_over_20_env_steps_in_float64(task):
    """The parity probe of test_fetch_parity (a gymnasium state with the arm moving, smooth open-loop
    actions; pick-and-place's fingers actuated, Slide's blocked: reset to 0 after each step, as gymnasium
    does), stepped by MjxPhysics and by MuJoCo C with gymnasium's control law. In both the fingers rest on
    their stops, whose rows flicker: the float32 gap of test_fetch_parity, which float64 does not have."""
    model = build_model(task)
    block = fs.TASKS[task].block_gripper
    start = fs.probe_start_states(task)[1]
    actions = fs.probe_actions(task)[1, :fs.PROBE_STEPS].astype(np.float64)
    fingers = fs._finger_qpos_adr(task)
    ctrl_qpos = np.array([model.jnt_qposadr[model.actuator_trnid[i, 0]] for i in range(model.nu)], dtype=int)
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    gripper, grip_site = model.body(GRIPPER_BODY).id, model.site(GRIP_SITE).id
    delta = np.asarray(GRIPPER_QUAT_DELTA)

    c = mujoco.MjData(model)
    c.qpos[:], c.qvel[:], c.qacc_warmstart[:] = start["qpos"], start["qvel"], start["warm"]
    mujoco.mj_forward(model, c)
    theirs = []
    for a in actions:
        c.mocap_pos[0] = c.xpos[gripper] + MOCAP_STEP * a[:3]
        quat = c.xquat[gripper] + delta
        c.mocap_quat[0] = quat / np.linalg.norm(quat)
        c.ctrl[:] = np.clip(c.qpos[ctrl_qpos] + a[3], low, high)
        mujoco.mj_step(model, c, 20)
        if block:
            c.qpos[fingers] = 0.0
            mujoco.mj_forward(model, c)
        theirs.append(c.site_xpos[grip_site].copy())

    ours = fs.mjx_float64_probe(task)
    gap = np.abs(ours - np.array(theirs)).max()
    moved = np.abs(np.array(theirs)[-1] - np.array(theirs)[0]).max()
    print(f"{task}: MJX (mjx_step) vs MuJoCo C, float64, {fs.PROBE_STEPS} steps: {gap:.2e} m "
          f"(grip moved {moved:.3f} m)")
    assert moved > 0.05
    assert gap < 1e-9
