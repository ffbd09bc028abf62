"""gymnasium-robotics' Fetch observation, reward and success, as jittable functions of the physics readout."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from envs.fetch.physics import Readout

OBSERVATION_SIZE = 25
GOAL_SIZE = 3
# The flat view is gymnasium's `spaces.flatten` of the Dict space: keys in sorted order.
FLAT_LAYOUT = (("achieved_goal", 3), ("desired_goal", 3), ("observation", 25))
FLAT_SIZE = sum(n for _, n in FLAT_LAYOUT)
EPS4 = 4.0 * 2.220446049250313e-16  # gymnasium's rotations._EPS4 (float64 epsilon x 4)


def mat2euler(mat: jax.Array) -> jax.Array:
    """gymnasium_robotics.utils.rotations.mat2euler for (..., 3, 3) matrices."""
    cy = jnp.sqrt(mat[..., 2, 2] ** 2 + mat[..., 1, 2] ** 2)
    regular = cy > EPS4
    z = jnp.where(regular, -jnp.arctan2(mat[..., 0, 1], mat[..., 0, 0]), -jnp.arctan2(-mat[..., 1, 0], mat[..., 1, 1]))
    y = -jnp.arctan2(-mat[..., 0, 2], cy)
    x = jnp.where(regular, -jnp.arctan2(mat[..., 1, 2], mat[..., 2, 2]), 0.0)
    return jnp.stack([x, y, z], -1)


def observation(readout: Readout, finger_qpos: jax.Array, finger_qvel: jax.Array, dt: float) -> jax.Array:
    """The 25 floats of gymnasium's `observation`, in its order."""
    grip_velp = readout.grip_velp * dt
    return jnp.concatenate([
        readout.grip_pos,
        readout.object_pos,
        readout.object_pos - readout.grip_pos,
        finger_qpos,
        mat2euler(readout.object_xmat.reshape(*readout.object_xmat.shape[:-1], 3, 3)),
        readout.object_velp * dt - grip_velp,
        readout.object_velr * dt,
        grip_velp,
        finger_qvel * dt,
    ], -1)


def flatten(obs: dict) -> jax.Array:
    return jnp.concatenate([obs[k] for k, _ in FLAT_LAYOUT], -1)


def unflatten(flat: jax.Array) -> dict:
    """Flat (..., 31) -> gymnasium's dict."""
    out, start = {}, 0
    for key, size in FLAT_LAYOUT:
        out[key] = flat[..., start:start + size]
        start += size
    return out


def goal_distance(achieved: jax.Array, desired: jax.Array) -> jax.Array:
    return jnp.linalg.norm(achieved - desired, axis=-1)


def finite_goals(achieved: jax.Array, desired: jax.Array) -> jax.Array:
    """(...) bool: every coordinate of both goals is finite (a NaN/inf state never counts as a success)."""
    return jnp.isfinite(achieved).all(-1) & jnp.isfinite(desired).all(-1)


def compute_reward(achieved: jax.Array, desired: jax.Array, threshold: float = 0.05,
                   form: str = "gymnasium") -> jax.Array:
    """Sparse reward over leading batch dims: -1/0 as gymnasium ("gymnasium") or 0/1 as the paper ("paper").

    For finite goals this is gymnasium's -(d > threshold) bit for bit; non-finite goals are a failure (-1, or 0
    in the paper's form), where gymnasium's comparison would read NaN > threshold as False, i.e. a success."""
    achieved, desired = jnp.asarray(achieved), jnp.asarray(desired)
    reached = finite_goals(achieved, desired) & (goal_distance(achieved, desired) <= threshold)
    reward = -(~reached).astype(jnp.float32)
    return reward + 1.0 if form == "paper" else reward


def is_success(achieved: jax.Array, desired: jax.Array, threshold: float = 0.05) -> jax.Array:
    """gymnasium's d < threshold as float32 (1/0); 0 where a goal is not finite."""
    achieved, desired = jnp.asarray(achieved), jnp.asarray(desired)
    return (finite_goals(achieved, desired) & (goal_distance(achieved, desired) < threshold)).astype(jnp.float32)
