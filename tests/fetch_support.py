"""Shared helpers for the Fetch tests: gymnasium oracles and one compiled rollout per (task, backend).

Each (task, backend) compiles one program, once per test session: `state_from_physics` (the forward
kinematics) followed by a 50-step rollout, over a batch that mixes open-loop probes (states copied from
gymnasium, fixed actions: the observation and dynamics tests) with demonstrator episodes from `reset`
(the task test). Sampling the resets is a second, tiny program.

On CPU the MJX batches run in a child process with the CPU split into MJX_DEVICES JAX devices
(`JAXPHASE_CPU_DEVICES`, which XLA reads once per process), so MJX uses every core, as `jaxphase bench`
measures it: the parity tests then check the sharded env, and its rollouts run on both cores (the compile,
about half of a batch's time, does not split). The one-device path differs from it only by rounding:
`chunked_vmap` over devices equals `jax.vmap` exactly (tests/test_mjx_devices.py).
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import envs.fetch  # noqa: F401  (sets the XLA flag before JAX starts)
import gymnasium as gym
import gymnasium_robotics
import jax
import jax.numpy as jnp
import mujoco

from envs.fetch import rules
from envs.fetch.config import FetchConfig
from envs.fetch.env import GRIPPER_QUAT_DELTA, MOCAP_STEP, Fetch
from envs.fetch.model import TASKS, build_model
from envs.fetch.physics import FINGER_JOINTS, GRIPPER_BODY, MjxPhysics, PhysicsState, _Indices

gym.register_envs(gymnasium_robotics)

HORIZON = 50
PROBES = 8          # open-loop dynamics probes per batch
PROBE_STEPS = 20
# demonstrator episodes per backend: MuJoCo C is cheap, so Slide (success ~0.27) gets enough episodes
# for its 5-point tolerance to be ~2 standard errors; MJX runs the minimum of 200.
EPISODES = {("pick-and-place", "mujoco"): 200, ("slide", "mujoco"): 1000,
            ("pick-and-place", "mjx"): 200, ("slide", "mjx"): 200}
GYM_EPISODES = {"pick-and-place": 200, "slide": 600}
# MJX chunk size per task, dividing PROBES + 200 over MJX_DEVICES without padding. Pick-and-place puts its
# probes alone in their chunk: in a chunk shared with demonstrator episodes (grasps, many solver rows) the
# probes' float32 MJX results differ from C's by 2e-5 to 3e-5 m over 20 steps, against 5e-7 to 6e-7 alone
# (measured on one device; the cause was not traced: presumably XLA:CPU rounds a bigger batch differently
# and the solver's discrete stopping rules amplify it; test_backends_agree_before_contact). Slide keeps 4 big
# chunks (in float32 physics its probes missed 1e-5 anyway, at the finger stops; in float64 they are exact).
CHUNK = {"pick-and-place": PROBES, "slide": 52}
MJX_DEVICES = 2     # JAX devices of the MJX child process (one per core on the 2-core CI machine)
# FetchConfig.mjx_precision of the MJX envs: float64 physics, the CPU default, whose parity the tests assert
# (also on an accelerator, where "auto" would be float32); benchmarks/pilots/finger_stops.py sets each precision
MJX_PRECISION = "float64"


def gym_env(task: str):
    return gym.make(TASKS[task].gym_id).unwrapped


def gym_flat(obs: dict) -> np.ndarray:
    return np.concatenate([obs["achieved_goal"], obs["desired_goal"], obs["observation"]])


def gym_physics(g) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return g.data.qpos.copy(), g.data.qvel.copy(), g.data.qacc_warmstart.copy()


@functools.lru_cache(maxsize=None)
def fetch_env(task: str, backend: str) -> Fetch:
    return Fetch(FetchConfig(task=task, backend=backend, mjx_chunk=CHUNK[task], mjx_precision=MJX_PRECISION))


@functools.lru_cache(maxsize=None)
def compiled(task: str, backend: str):
    env = fetch_env(task, backend)
    sample = jax.jit(jax.vmap(env.initial_physics))
    rule = rules.RULES[task]

    def rollout(physics, goals, open_loop, use_rule):
        state = jax.vmap(env.state_from_physics)(physics, goals)
        first = state.obs

        def body(state, a_open):
            a = jnp.where(use_rule[:, None], rule(state.obs), a_open)
            state = jax.vmap(env.step)(state, a)
            return state, (state.obs, state.metrics["step_success"])

        _, (obs, success) = jax.lax.scan(body, state, jnp.swapaxes(open_loop, 0, 1))
        return first, jnp.swapaxes(obs, 0, 1), jnp.swapaxes(success, 0, 1)

    return env, sample, jax.jit(rollout)


# Pick-and-place probes whose fingers are held clear of their joint stops (see probe_actions); the others
# drive the fingers into the stops. Slide's blocked fingers rest on their closed stop in every probe.
CLEAR_PROBES = tuple(range(PROBES // 2, PROBES))
FINGERS_CLEAR_AT = 0.025  # finger joint position (m) the clear probes hold: mid-way between its stops, 0 and 0.05


def probe_actions(task: str, seed: int = 0) -> np.ndarray:
    """(PROBES, HORIZON, 4) smooth open-loop actions that keep the gripper away from the object and,
    in Slide, lift it off the table first (no contact: the regime where exact parity is expected).

    The fingers (pick-and-place): in probes 0-3 they follow a sinusoid of +-0.6 and so hit their joint
    stops; in CLEAR_PROBES the first action moves them to FINGERS_CLEAR_AT and the rest hold them there
    (ctrl = finger qpos + a[3]), so no joint stop is touched after the first step (where a start state
    with the fingers flying open hits the open stop once)."""
    rng = np.random.default_rng(seed)
    t = np.arange(HORIZON)[None, :, None]
    phase = rng.uniform(0, 2 * np.pi, (PROBES, 1, 4))
    a = 0.6 * np.sin(0.3 * t + phase)
    a[..., 2] = 0.5 + 0.3 * np.sin(0.2 * t[..., 0] + phase[..., 2])  # mostly upward
    if TASKS[task].block_gripper:
        a[..., 3] = 0.0
    else:
        starts = probe_start_states(task, seed)
        fingers = _finger_qpos_adr(task)
        for i in CLEAR_PROBES:
            a[i, :, 3] = 0.0
            a[i, 0, 3] = FINGERS_CLEAR_AT - starts[i]["qpos"][fingers].mean()
    return a.astype(np.float32)


def _finger_qpos_adr(task: str) -> np.ndarray:
    return _Indices(build_model(task)).finger_qpos


def finger_stop_switches(task: str, starts: tuple[dict, ...], actions: np.ndarray) -> np.ndarray:
    """(PROBES,) how many times, over PROBE_STEPS env steps of MuJoCo C on the simplified model (gymnasium's
    control law, its float64 state carried between steps), the set of active finger joint-stop rows changes
    from one substep to the next. Such a switch is decided by the sign of a distance near 0, which float32
    (MJX) and float64 (C) can round apart (see test_fetch_parity)."""
    m = build_model(task)
    d = mujoco.MjData(m)
    fingers = {m.joint(n).id for n in FINGER_JOINTS}
    adr = _finger_qpos_adr(task)
    ctrl_qpos = np.array([m.jnt_qposadr[m.actuator_trnid[i, 0]] for i in range(m.nu)], int)
    low, high = m.actuator_ctrlrange[:, 0], m.actuator_ctrlrange[:, 1]
    gripper = m.body(GRIPPER_BODY).id
    out = np.zeros(len(starts), int)
    for i, s in enumerate(starts):
        d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = s["qpos"], s["qvel"], s["warm"]
        mujoco.mj_forward(m, d)
        active = None
        for a in np.clip(actions[i, :PROBE_STEPS].astype(np.float64), -1.0, 1.0):
            d.mocap_pos[0] = d.xpos[gripper] + MOCAP_STEP * a[:3]
            quat = d.xquat[gripper] + np.asarray(GRIPPER_QUAT_DELTA)
            d.mocap_quat[0] = quat / np.linalg.norm(quat)
            if m.nu:
                d.ctrl[:] = np.clip(d.qpos[ctrl_qpos] + a[3], low, high)
            for _ in range(TASKS[task].n_substeps):
                mujoco.mj_step(m, d)
                rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT
                now = frozenset(int(j) for j in d.efc_id[rows] if int(j) in fingers)
                out[i] += active is not None and now != active
                active = now
            if TASKS[task].block_gripper:
                d.qpos[adr] = 0.0
                mujoco.mj_forward(m, d)
    return out


def probe_start_states(task: str, seed: int = 0) -> tuple[dict, ...]:
    return _probe_start_states(task, seed)  # one cache entry per (task, seed), however it is called


@functools.lru_cache(maxsize=None)
def _probe_start_states(task: str, seed: int) -> tuple[dict, ...]:
    """PROBES gymnasium states: a reset, a few random actions (so the arm moves: non-zero velocities), then
    the object put back at rest out of the gripper's way (far -y corner), and gymnasium's observation there
    (after mj_forward, i.e. the kinematics of the current qpos, as after a reset). Slide's blocked gripper
    starts on the table, so it is first lifted by two upward steps: the probes start without any contact."""
    g = gym_env(task)
    rng = np.random.default_rng(seed)
    out = []
    adr = g.model.jnt_qposadr[mujoco.mj_name2id(g.model, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")]
    dof = g.model.jnt_dofadr[mujoco.mj_name2id(g.model, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")]
    for i in range(PROBES):
        g.reset(seed=seed + i)
        for _ in range(2 if TASKS[task].block_gripper else 0):
            g.step(np.array([0.0, 0.0, 1.0, 0.0]))
        for _ in range(i % 4):
            g.step(rng.uniform(-1, 1, 4) * np.array([1, 1, 0.3, 1]))
        g.data.qpos[adr:adr + 7] = np.r_[g.initial_gripper_xpos[:2] + np.array([0.1, -0.25]), g.height_offset, 1, 0, 0, 0]
        g.data.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(g.model, g.data)
        qpos, qvel, warm = gym_physics(g)
        out.append({"qpos": qpos, "qvel": qvel, "warm": warm, "goal": g.goal.copy(), "obs": gym_flat(g._get_obs())})
    return tuple(out)


def mjx_float64_probe(task: str) -> np.ndarray:
    """(PROBE_STEPS, 3) grip positions of probe 1 stepped by MjxPhysics in float64 (state carried in float64,
    gymnasium's control law), from one jitted program: the forward kinematics, then a `lax.scan` of env steps."""
    model = build_model(task)
    start = probe_start_states(task)[1]
    actions = probe_actions(task)[1, :PROBE_STEPS].astype(np.float64)
    ctrl_qpos = np.array([model.jnt_qposadr[model.actuator_trnid[i, 0]] for i in range(model.nu)], dtype=int)
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    with jax.enable_x64(True):
        physics = MjxPhysics(model, TASKS[task].n_substeps, block_gripper=TASKS[task].block_gripper)

        @jax.jit
        def rollout(state, actions):
            state, readout = physics.forward(state)

            def body(carry, a):
                state, r = carry
                quat = r.gripper_xquat + jnp.asarray(GRIPPER_QUAT_DELTA)
                ctrl = jnp.clip(state.qpos[ctrl_qpos] + a[3], low, high)
                state, r = physics.step(state, r.gripper_xpos + MOCAP_STEP * a[:3], quat / jnp.linalg.norm(quat),
                                        ctrl)
                return (state, r), r.grip_pos

            return jax.lax.scan(body, (state, readout), actions)[1]

        state = PhysicsState(*(jnp.asarray(start[k], jnp.float64) for k in ("qpos", "qvel", "warm")))
        return np.asarray(rollout(state, jnp.asarray(actions)))


def gym_probe_grip(task: str, starts: list[dict], actions: np.ndarray) -> np.ndarray:
    """(PROBES, PROBE_STEPS, 3) gymnasium grip positions under the open-loop probe actions."""
    g = gym_env(task)
    out = np.zeros((PROBES, PROBE_STEPS, 3))
    for i, s in enumerate(starts):
        g.reset(seed=0)
        g.data.qpos[:], g.data.qvel[:], g.data.qacc_warmstart[:] = s["qpos"], s["qvel"], s["warm"]
        g.goal = s["goal"].copy()
        mujoco.mj_forward(g.model, g.data)
        for t in range(PROBE_STEPS):
            obs, *_ = g.step(actions[i, t].astype(np.float64))
            out[i, t] = obs["observation"][:3]
    return out


@functools.lru_cache(maxsize=None)
def gym_demo_success(task: str, episodes: int, seed: int = 10_000) -> tuple[float, float]:
    """(final success rate, mean per-step success) of the rule demonstrator in the gymnasium env."""
    g = gym_env(task)
    rule = jax.jit(rules.RULES[task])
    final, per_step = [], []
    for ep in range(episodes):
        obs, _ = g.reset(seed=seed + ep)
        hits = []
        for _ in range(HORIZON):
            a = np.asarray(rule(jnp.asarray(gym_flat(obs), jnp.float32)), np.float64)
            obs, _, _, _, info = g.step(a)
            hits.append(info["is_success"])
        final.append(hits[-1])
        per_step.append(np.mean(hits))
    return float(np.mean(final)), float(np.mean(per_step))


ARRAYS = ("actions", "probe_obs", "probe_first_obs", "success", "initial_obs", "episode_head")


@functools.lru_cache(maxsize=None)
def jax_batch(task: str, backend: str, seed: int = 0) -> dict:
    """One batch through (task, backend): PROBES open-loop probes from gymnasium states + demo episodes.
    MJX runs in a child process over MJX_DEVICES devices (unless this process is already split)."""
    if backend == "mjx" and jax.default_backend() == "cpu" and jax.device_count() < MJX_DEVICES:
        return _batch_in_split_child(task, seed)
    return _batch_here(task, backend, seed)


_CHILD_FAILURES: dict = {}  # a failed child is not run again by the next test that needs its batch
REPO = Path(__file__).resolve().parents[1]


def _batch_in_split_child(task: str, seed: int) -> dict:
    if (task, seed) in _CHILD_FAILURES:
        raise AssertionError(_CHILD_FAILURES[task, seed])
    code = (f"import sys; sys.path[:0] = [{str(REPO)!r}, {str(REPO / 'tests')!r}]; import fetch_support as fs; "
            f"fs.save_batch({task!r}, 'mjx', {seed}, sys.argv[1])")
    env = {**os.environ, "JAXPHASE_CPU_DEVICES": str(MJX_DEVICES)}
    env.pop("JAXPHASE_XLA_FLAGS", None)  # the child needs the package's fusion flag
    # no device count of the parent's, and full optimisation: this child runs hundreds of MJX episodes
    drop = ("--xla_force_host_platform_device_count", "--xla_backend_optimization_level", "--xla_llvm_disable_expensive_passes",
            "--xla_cpu_opt_preset")
    flags = [f for f in env.pop("XLA_FLAGS", "").split() if not f.startswith(drop)]
    if flags:
        env["XLA_FLAGS"] = " ".join(flags)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "batch.npz"
        try:
            proc = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, env=env,
                                  cwd=REPO, timeout=900)
            failure = None if proc.returncode == 0 else (
                f"MJX batch child ({task}) exited {proc.returncode}\nstdout: {proc.stdout[-1000:]}\n"
                f"stderr: {proc.stderr[-3000:]}")
        except subprocess.TimeoutExpired as err:
            failure = f"MJX batch child ({task}) ran past {err.timeout} s\nstderr: {str(err.stderr)[-3000:]}"
        if failure:
            _CHILD_FAILURES[task, seed] = failure
            raise AssertionError(failure)
        with np.load(path) as f:
            out = {k: f[k] for k in ARRAYS}
            out["devices"] = json.loads(str(f["devices"]))
    out["starts"] = probe_start_states(task)
    return out


def save_batch(task: str, backend: str, seed: int, path: str) -> None:
    """Run `_batch_here` and write its arrays and where they ran to `path` (the child's half of the above)."""
    batch = _batch_here(task, backend, seed)
    np.savez(path, devices=json.dumps(batch["devices"]), **{k: batch[k] for k in ARRAYS})


def _batch_here(task: str, backend: str, seed: int) -> dict:
    env, sample, rollout = compiled(task, backend)
    starts = probe_start_states(task)
    n = EPISODES[task, backend]
    physics, goals = sample(jax.random.split(jax.random.PRNGKey(seed), n))
    probe = PhysicsState(*(jnp.asarray(np.stack([s[k] for s in starts]), jnp.float32) for k in ("qpos", "qvel", "warm")))
    physics = jax.tree.map(lambda a, b: jnp.concatenate([a, b]), probe, physics)
    goals = jnp.concatenate([jnp.asarray(np.stack([s["goal"] for s in starts]), jnp.float32), goals])
    actions = np.zeros((PROBES + n, HORIZON, 4), np.float32)
    actions[:PROBES] = probe_actions(task)
    use_rule = jnp.arange(PROBES + n) >= PROBES
    out = rollout(physics, goals, jnp.asarray(actions), use_rule)
    devices = {"physics": getattr(env.physics, "devices", 1),
               "observations": len(out[1].sharding.device_set), "replicated": out[1].sharding.is_fully_replicated}
    first, obs, success = (np.asarray(x) for x in out)
    return {"starts": starts, "actions": actions[:PROBES], "probe_obs": obs[:PROBES], "probe_first_obs": first[:PROBES],
            "success": success[PROBES:], "initial_obs": first, "episode_head": obs[PROBES:, :1], "devices": devices}
