"""FetchPickAndPlace and FetchSlide as Brax `Env`s over a choice of physics backend.

Everything above the physics is this one jittable code path, whichever backend steps the model: the
reset distribution, the mocap and gripper control, the observation, the reward and success. The semantics
are gymnasium-robotics' v4 envs (../shared/spec/fetch.md); `tests/test_fetch_parity.py` checks them.
"""

from __future__ import annotations

import contextlib
import functools
import io

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct

with contextlib.redirect_stdout(io.StringIO()):  # brax imports mjx, which prints "Failed to import warp"
    from brax.envs.base import Env, State

from envs import brax_compat
from envs.contract import Demonstrator, EpisodeMetrics
from envs.fetch import observation as fobs
from envs.fetch import rules
from envs.fetch.config import FetchConfig
from envs.fetch.model import TASKS, TaskSpec, build_model
from envs.fetch.physics import MjxPhysics, MujocoPhysics, PhysicsState, Readout, _Indices

brax_compat.install()  # Brax's own trainers call jax.device_put_replicated (gone in jax 0.10)

ACTION_SIZE = 4
MOCAP_STEP = 0.05
GRIPPER_QUAT_DELTA = (1.0, 0.0, 1.0, 0.0)
SETUP_OFFSET = (-0.498, 0.005, -0.431)
SETUP_STEPS = 10


@struct.dataclass
class FetchState:
    """The env's pipeline state: physics arrays, the last readout, the goal and the step count."""

    physics: PhysicsState
    readout: Readout
    goal: jax.Array
    t: jax.Array


@functools.lru_cache(maxsize=None)
def settled_state(task_name: str) -> dict:
    """gymnasium's `_env_setup`, run once in MuJoCo C on the simplified model (deterministic).

    Returns the settled qpos/qvel, the initial grip position `ig` and the object's height offset.
    """
    task = TASKS[task_name]
    m = build_model(task_name)
    d = mujoco.MjData(m)
    for name, value in task.initial_qpos:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        adr = m.jnt_qposadr[j]
        d.qpos[adr:adr + len(value)] = value
    mujoco.mj_forward(m, d)
    idx = _Indices(m)
    target = np.array(SETUP_OFFSET) + np.array([0.0, 0.0, task.gripper_extra_height]) + d.site_xpos[idx.grip_site]
    d.mocap_pos[0] = target
    d.mocap_quat[0] = GRIPPER_QUAT_DELTA
    for _ in range(SETUP_STEPS):
        mujoco.mj_step(m, d, task.n_substeps)
    obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")
    return {
        "qpos": d.qpos.copy(), "qvel": d.qvel.copy(),
        "initial_grip": d.site_xpos[idx.grip_site].copy(), "height_offset": float(d.site_xpos[idx.object_site][2]),
        "object_qpos_adr": int(m.jnt_qposadr[obj]),
    }


def default_backend() -> str:
    """MuJoCo C on CPU, MJX where JAX runs on an accelerator."""
    return "mujoco" if jax.default_backend() == "cpu" else "mjx"


def mjx_precision(setting: str) -> str:
    """FetchConfig.mjx_precision resolved: "auto" is float64 on CPU (10-16% slower than float32 there, and Slide's
    success rate needs it: docs/fetch.md), float32 on an accelerator."""
    if setting != "auto":
        return setting
    return "float64" if jax.default_backend() == "cpu" else "float32"


class Fetch(Env):
    """A Fetch task (pick-and-place or slide) with gymnasium's semantics.

    `state.obs` is the flat view (gymnasium's `spaces.flatten` of its observation dict: achieved_goal,
    desired_goal, observation = 31 floats); `observation_dict(state)` gives the dict. As Brax's own envs,
    the raw env never sets `done`; `info["truncation"]` turns 1 at the horizon.
    """

    # the paper's Fetch score is the share of steps at the goal; an episode's score counts them (envs.contract)
    episode_metrics = EpisodeMetrics(score={"step_success": 1.0}, success="step_success", headline="step_success")

    def __init__(self, config: FetchConfig | None = None, **overrides):
        config = config or FetchConfig()
        if overrides:
            import dataclasses

            config = dataclasses.replace(config, **overrides)
        self.config = config
        self.task: TaskSpec = TASKS[config.task]
        self.model = build_model(config.task)
        self.idx = _Indices(self.model)
        self.setup = settled_state(config.task)
        self.dt = self.task.n_substeps * float(self.model.opt.timestep)
        backend = config.backend if config.backend != "auto" else default_backend()
        if backend == "mjx":
            from envs.fetch import xla_flags

            xla_flags.warn_if_missing()
            self.physics = MjxPhysics(self.model, self.task.n_substeps, self.task.block_gripper, config.mjx_chunk,
                                      c_equality=config.mjx_c_equality, devices=config.mjx_devices,
                                      precision=mjx_precision(config.mjx_precision))
        else:
            self.physics = MujocoPhysics(self.model, self.task.n_substeps, self.task.block_gripper,
                                         config.threads or None)
        act = self.model.actuator_trnid[:, 0]
        self._ctrl_qpos = np.array([self.model.jnt_qposadr[j] for j in act], dtype=np.int32)
        self._ctrl_low = self.model.actuator_ctrlrange[:, 0].astype(np.float32)
        self._ctrl_high = self.model.actuator_ctrlrange[:, 1].astype(np.float32)

    # --- Brax Env API -------------------------------------------------------------------------
    @property
    def observation_size(self) -> int:
        return fobs.FLAT_SIZE

    @property
    def action_size(self) -> int:
        return ACTION_SIZE

    @property
    def backend(self) -> str:
        return self.physics.name

    @property
    def horizon(self) -> int:
        return self.config.horizon

    def reset(self, rng: jax.Array) -> State:
        return self.state_from_physics(*self.initial_physics(rng))

    def initial_physics(self, rng: jax.Array) -> tuple[PhysicsState, jax.Array]:
        """gymnasium's `_reset_sim` + `_sample_goal`: the settled state with the object moved, and a goal."""
        k_obj, k_goal = jax.random.split(rng)
        setup = self.setup
        ig = jnp.asarray(setup["initial_grip"], jnp.float32)
        object_xy = sample_object_xy(k_obj, ig[:2], self.task.obj_range)
        goal = sample_goal(k_goal, ig, self.task, setup["height_offset"])
        adr = setup["object_qpos_adr"]
        qpos = jnp.asarray(setup["qpos"], jnp.float32).at[adr:adr + 2].set(object_xy)
        nv = self.model.nv
        physics = PhysicsState(qpos, jnp.asarray(setup["qvel"], jnp.float32), jnp.zeros((nv,), jnp.float32))
        return physics, goal

    def state_from_physics(self, physics: PhysicsState, goal: jax.Array, t: jax.Array | int = 0) -> State:
        """An env state at a given physics state (e.g. one copied from gymnasium's MjData) and goal."""
        physics, readout = self.physics.forward(physics)
        pipeline = FetchState(physics, readout, jnp.asarray(goal, jnp.float32), jnp.asarray(t, jnp.int32))
        obs = self._observe(pipeline)
        zero = jnp.zeros((), jnp.float32)
        success = fobs.is_success(readout.object_pos, pipeline.goal, self.task.distance_threshold)
        metrics = success_metrics(success, pipeline.t, self.config.horizon)
        return State(pipeline, obs, zero, zero, metrics, {"truncation": zero, "is_success": success})

    def step(self, state: State, action: jax.Array) -> State:
        """One env step. `action`: shape (4,) per env (`jax.vmap` for batches; another shape raises ValueError
        at trace time); non-finite components read as 0, then clipped to [-1, 1] (`sanitize_action`).
        metrics: `step_success` (this step's success) and `final_success` (`success_metrics`)."""
        pipeline: FetchState = state.pipeline_state
        mocap_pos, mocap_quat, ctrl = self.control(pipeline, action)
        physics, readout = self.physics.step(pipeline.physics, mocap_pos, mocap_quat, ctrl)
        pipeline = pipeline.replace(physics=physics, readout=readout, t=pipeline.t + 1)
        obs = self._observe(pipeline)
        thr = self.task.distance_threshold
        reward = fobs.compute_reward(readout.object_pos, pipeline.goal, thr, self.config.reward_form)
        success = fobs.is_success(readout.object_pos, pipeline.goal, thr)
        truncation = (pipeline.t >= self.config.horizon).astype(jnp.float32)
        metrics = {**state.metrics, **success_metrics(success, pipeline.t, self.config.horizon)}
        info = {**state.info, "truncation": truncation, "is_success": success}
        return state.replace(pipeline_state=pipeline, obs=obs, reward=reward, metrics=metrics, info=info)

    # --- the shared control and observation code ----------------------------------------------
    def control(self, pipeline: FetchState, action: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        """gymnasium's `_set_action`: mocap reset to the gripper link, moved by 0.05 a[:3], fixed rotation;
        finger position targets = finger qpos + a[3], clamped to the ctrl range (none when blocked). The action
        is `sanitize_action`'s: shape (4,) checked, non-finite components read as 0, clipped to [-1, 1]."""
        a = sanitize_action(action)
        r = pipeline.readout
        mocap_pos = r.gripper_xpos + MOCAP_STEP * a[:3]
        quat = r.gripper_xquat + jnp.asarray(GRIPPER_QUAT_DELTA, jnp.float32)
        mocap_quat = quat / jnp.linalg.norm(quat)  # MuJoCo normalises the mocap quaternion itself
        grip = 0.0 if self.task.block_gripper else a[3]
        ctrl = jnp.clip(pipeline.physics.qpos[self._ctrl_qpos] + grip, self._ctrl_low, self._ctrl_high)
        return mocap_pos, mocap_quat, ctrl

    def _observe(self, pipeline: FetchState) -> jax.Array:
        return fobs.flatten(self.observation_dict_of(pipeline))

    def observation_dict_of(self, pipeline: FetchState) -> dict:
        q, v = pipeline.physics.qpos, pipeline.physics.qvel
        obs = fobs.observation(pipeline.readout, q[self.idx.finger_qpos], v[self.idx.finger_dof], self.dt)
        return {"observation": obs, "achieved_goal": pipeline.readout.object_pos, "desired_goal": pipeline.goal}

    def observation_dict(self, state: State) -> dict:
        """gymnasium's observation dict (observation 25, achieved_goal 3, desired_goal 3)."""
        return fobs.unflatten(state.obs)

    def compute_reward(self, achieved_goal: jax.Array, desired_goal: jax.Array, info: object = None) -> jax.Array:
        """gymnasium's `compute_reward(achieved_goal, desired_goal, info)` (what HER relabels with): the sparse
        reward over any leading batch dims ((..., 3) goals -> (...) float32) in this env's reward form (-1/0 as
        gymnasium, or the paper's 0/1 = gymnasium's + 1). `info` is ignored, as gymnasium's Fetch envs ignore it
        (optional: the two-argument call still works). Jittable; non-finite goals read as a failure."""
        del info
        return fobs.compute_reward(achieved_goal, desired_goal, self.task.distance_threshold, self.config.reward_form)

    @property
    def goal_slices(self) -> dict[str, tuple[int, int]]:
        """Where the goals sit in the flat observation: {"achieved_goal": (start, stop), "desired_goal": ...}
        (what HER replaces and reads)."""
        out, start = {}, 0
        for key, size in fobs.FLAT_LAYOUT:
            out[key] = (start, start + size)
            start += size
        return {k: out[k] for k in ("achieved_goal", "desired_goal")}

    @property
    def reward_range(self) -> tuple[float, float]:
        """The per-step reward's bounds in this env's reward form."""
        return (-1.0, 0.0) if self.config.reward_form == "gymnasium" else (0.0, 1.0)

    def is_success(self, achieved: jax.Array, desired: jax.Array) -> jax.Array:
        return fobs.is_success(achieved, desired, self.task.distance_threshold)

    # --- demonstrators ------------------------------------------------------------------------
    def rule_action(self, state: State) -> jax.Array:
        """The task's deterministic rule demonstrator on this state's observation."""
        return rules.RULES[self.task.name](state.obs)

    def demonstrator(self, state: State, key: jax.Array, eps: float = 0.2, jitter: float = 0.0,
                     per_step: bool = False) -> tuple[jax.Array, jax.Array]:
        """The stochastic rule demonstrator's action and its behaviour log-probability (`per_step`: one noise
        draw for the whole action, as PyFlags' per-step player)."""
        return rules.demonstrator_action(self.task.name, state.obs, key, eps, jitter, per_step)

    def make_demonstrator(self, noise: float = 0.2, jitter: float = 0.0, per_step: bool = False,
                          label: str = "rule", q: str = "density") -> Demonstrator:
        """The task's rule player as an `envs.contract.Demonstrator` (label: the clean `rule_action`)."""
        if label != "rule":
            raise ValueError(f"Fetch demonstrator label={label!r}: allowed values are ['rule']")
        if q != "density":
            raise ValueError(f"Fetch demonstrator q={q!r}: allowed values are ['density'] (the authors' constant q "
                             f"is PyFlags')")
        return Demonstrator(act=lambda state, key: self.demonstrator(state, key, noise, jitter, per_step),
                            label=self.rule_action,
                            settings={"noise": noise, "jitter": jitter, "per_step": per_step, "label": label, "q": q})

    def render(self, state: State, width: int = 480, height: int = 480, camera: str | int = -1) -> np.ndarray:
        """(height, width, 3) uint8 frame of one (unbatched) state with MuJoCo's offscreen renderer."""
        from envs.fetch.render import render

        return render(self, state, width, height, camera)


def sanitize_action(action: jax.Array) -> jax.Array:
    """A per-env action as the physics gets it: float32, non-finite components (NaN, +-inf) read as 0 (as
    PyFlags reads NaN), then clipped to [-1, 1]. Raises ValueError unless its shape is (4,): shapes are static,
    so the check runs at trace time, and under `vmap` it sees the per-env shape."""
    shape = tuple(jnp.shape(action))
    if shape != (ACTION_SIZE,):
        raise ValueError(f"a Fetch action has shape ({ACTION_SIZE},) (dx, dy, dz, gripper), got shape {shape}"
                         " (a batch goes through jax.vmap(env.step))")
    a = jnp.asarray(action).astype(jnp.float32)
    return jnp.clip(jnp.where(jnp.isfinite(a), a, 0.0), -1.0, 1.0)


def success_metrics(success: jax.Array, t: jax.Array, horizon: int) -> dict[str, jax.Array]:
    """The env's success metrics at step count `t`: `step_success` (this step's is_success) and `final_success`
    (is_success on the horizon step, t == horizon, where `info["truncation"]` turns 1; 0 on every other step).
    Summed over an episode (as Brax's evaluator sums metrics): the number of successful steps, and 1 or 0 for
    whether the episode ended in success."""
    final = jnp.where(jnp.asarray(t) == horizon, success, jnp.zeros_like(success))
    return {"step_success": success, "final_success": final}


def sample_object_xy(key: jax.Array, centre_xy: jax.Array, obj_range: float) -> jax.Array:
    """centre + U(-r, r)^2, redrawn while closer than 0.1 to the centre (gymnasium's rejection loop)."""

    def draw(k):
        return centre_xy + jax.random.uniform(k, (2,), jnp.float32, -obj_range, obj_range)

    def far(xy):
        return jnp.linalg.norm(xy - centre_xy) >= 0.1

    def body(carry):
        k, _ = carry
        k, sub = jax.random.split(k)
        return k, draw(sub)

    _, xy = jax.lax.while_loop(lambda c: ~far(c[1]), body, (key, centre_xy))
    return xy


def sample_goal(key: jax.Array, initial_grip: jax.Array, task: TaskSpec, height_offset: float) -> jax.Array:
    """ig + U(-tr, tr)^3 + offset with z = the object's height; in the air half the time (+U(0, 0.45))."""
    k_box, k_air, k_h = jax.random.split(key, 3)
    r = task.target_range
    goal = initial_grip + jax.random.uniform(k_box, (3,), jnp.float32, -r, r) + jnp.asarray(task.target_offset, jnp.float32)
    z = jnp.float32(height_offset)
    if task.target_in_the_air:
        lift = jax.random.uniform(k_h, (), jnp.float32, 0.0, 0.45)
        z = z + jnp.where(jax.random.uniform(k_air, ()) < 0.5, lift, 0.0)
    return goal.at[2].set(z)


def make_fetch(task: str = "pick-and-place", **kwargs) -> Fetch:
    """Fetch(FetchConfig(task=task, **kwargs))."""
    return Fetch(FetchConfig(task=task, **kwargs))
