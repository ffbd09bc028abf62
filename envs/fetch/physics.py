"""Two physics backends for the Fetch envs behind one functional interface.

Both step the simplified model (`envs.fetch.model`) and exchange only small arrays with the env:

- `PhysicsState` (qpos, qvel, qacc_warmstart): what MuJoCo carries from one step to the next for this
  model (no activations, no plugins). It lives in the env state, so `lax.scan`, `vmap` and checkpoints
  treat both backends the same.
- `Readout`: the kinematic quantities the env needs after a step, read exactly as gymnasium reads them
  from `MjData` after `mj_step`: site positions and the gripper link's pose from the kinematics of the
  last substep (computed before its integration), and site velocities as that kinematics' Jacobian times
  the new qvel.

`MjxPhysics` runs MJX inside the traced program. Under `vmap` it first splits the batch over the local JAX
devices by `shard_map` when there are several (on CPU: `JAXPHASE_CPU_DEVICES=N`, one device per core), then
runs each share in chunks of `chunk` envs one after another by `lax.map` (a plain vmap at batch 256 does
not compile in reasonable time on XLA:CPU, see ../shared/spec/fetch.md). Each substep is
`envs.fetch.mjx_step.step`, MJX with the equality constraints' reference acceleration of MuJoCo C 3.11, so
both backends step the same dynamics.
`MujocoPhysics` steps MuJoCo C from inside `jit` as an XLA FFI custom call (`envs.host_ffi`; batched with
`vmap_method="broadcast_all"`), on a persistent pool of one thread per core, each with its own `MjData`
(MuJoCo releases the GIL while it steps). The call's target is named by the model's contents, its substeps,
gripper rule, thread count and step kind, so a program that steps it is the same text in every process and
JAX's persistent compilation cache stores it; through `jax.pure_callback` (`call="callback"`, and the fallback
where the FFI header is not the one `envs.host_ffi` copies or JAX's default backend is not the CPU) no such
program is ever cached. Both calls run the same host function and give the same numbers, bit for bit.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import hashlib
import io
import os
import threading
from typing import Callable

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from flax import struct
from jax.extend.core import jaxpr_as_fun

from envs import host_ffi

GRIP_SITE = "robot0:grip"
OBJECT_SITE = "object0"
GRIPPER_BODY = "robot0:gripper_link"
FINGER_JOINTS = ("robot0:r_gripper_finger_joint", "robot0:l_gripper_finger_joint")  # gymnasium's order


@struct.dataclass
class PhysicsState:
    qpos: jax.Array
    qvel: jax.Array
    qacc_warmstart: jax.Array


@struct.dataclass
class Readout:
    grip_pos: jax.Array       # (3,) grip site position
    object_pos: jax.Array     # (3,) object site position
    object_xmat: jax.Array    # (9,) object site rotation matrix, row major
    grip_velp: jax.Array      # (3,) grip site linear velocity (not yet x dt)
    object_velp: jax.Array    # (3,) object site linear velocity
    object_velr: jax.Array    # (3,) object site angular velocity
    gripper_xpos: jax.Array   # (3,) gripper link body position (the mocap is reset to it)
    gripper_xquat: jax.Array  # (4,)


READOUT_SIZES = {"grip_pos": 3, "object_pos": 3, "object_xmat": 9, "grip_velp": 3, "object_velp": 3,
                 "object_velr": 3, "gripper_xpos": 3, "gripper_xquat": 4}
READOUT_WIDTH = sum(READOUT_SIZES.values())


def split_readout(flat: jax.Array) -> Readout:
    """(..., READOUT_WIDTH) -> Readout."""
    parts, start = {}, 0
    for name, size in READOUT_SIZES.items():
        parts[name] = flat[..., start:start + size]
        start += size
    return Readout(**parts)


class _Indices:
    """Names resolved to indices once per model."""

    def __init__(self, model: mujoco.MjModel):
        site = lambda n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n)  # noqa: E731
        self.grip_site = site(GRIP_SITE)
        self.object_site = site(OBJECT_SITE)
        self.gripper_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, GRIPPER_BODY)
        joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in FINGER_JOINTS]
        self.finger_qpos = np.array([model.jnt_qposadr[j] for j in joints])
        self.finger_dof = np.array([model.jnt_dofadr[j] for j in joints])


def mujoco_readout(model: mujoco.MjModel, data: mujoco.MjData, idx: _Indices, out: np.ndarray,
                   jacp: np.ndarray, jacr: np.ndarray) -> None:
    """Fill `out` (READOUT_WIDTH,) from `data` as gymnasium's observation code reads it."""
    mujoco.mj_jacSite(model, data, jacp, None, idx.grip_site)
    grip_velp = jacp @ data.qvel
    mujoco.mj_jacSite(model, data, jacp, jacr, idx.object_site)
    out[:] = np.concatenate([
        data.site_xpos[idx.grip_site], data.site_xpos[idx.object_site], data.site_xmat[idx.object_site],
        grip_velp, jacp @ data.qvel, jacr @ data.qvel,
        data.xpos[idx.gripper_body], data.xquat[idx.gripper_body],
    ])


CALLS = ("ffi", "callback")


def _write(rets: list[np.ndarray], outs: tuple[np.ndarray, ...]) -> None:
    for ret, out in zip(rets, outs, strict=True):
        ret[...] = out


def model_digest(model: mujoco.MjModel) -> str:
    """A short hash of the compiled model's contents (`mj_saveModel`): equal models, equal digests."""
    buf = np.empty(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return hashlib.sha256(buf.tobytes()).hexdigest()[:16]


class MujocoPhysics:
    """MuJoCo C on all cores, called from jit as an XLA FFI custom call (or through `jax.pure_callback`)."""

    name = "mujoco"

    def __init__(self, model: mujoco.MjModel, n_substeps: int, block_gripper: bool, threads: int | None = None,
                 call: str = "ffi"):
        if call not in CALLS:
            raise ValueError(f"MujocoPhysics call={call!r}: allowed values are {list(CALLS)}")
        self.model = model
        self.n_substeps = n_substeps
        self.block_gripper = block_gripper
        self.idx = _Indices(model)
        self.threads = max(1, threads or os.cpu_count() or 1)
        # the FFI target is registered for XLA:CPU; a MuJoCo C env on an accelerator keeps the callback
        cpu = jax.default_backend() == "cpu"
        self.call = call if host_ffi.available() and cpu else "callback"
        self._pool = concurrent.futures.ThreadPoolExecutor(self.threads, thread_name_prefix="jaxphase-mujoco")
        self._workers = [self._make_worker() for _ in range(self.threads)]
        # one batch at a time on the workers' MjData: XLA calls the physics from one thread per device (pmap,
        # shard_map over several CPU devices), and two batches on one MjData crash MuJoCo
        self._busy = threading.Lock()
        if self.call == "ffi":
            stem = f"jaxphase_mujoco_{model_digest(model)}_{n_substeps}_{int(block_gripper)}_{self.threads}"
            # one handler a name and process: the first instance's host functions serve every equal one
            self._targets = {step: f"{stem}_{'step' if step else 'forward'}" for step in (False, True)}
            for step, target in self._targets.items():
                host = self._host(step)
                host_ffi.register(target, lambda args, rets, host=host: _write(rets, host(*args)))

    def _make_worker(self):
        m = self.model
        return mujoco.MjData(m), np.zeros((3, m.nv)), np.zeros((3, m.nv))

    # --- host side ---------------------------------------------------------------------------------
    def _run(self, work: Callable[[int, int, tuple], None], batch: int) -> None:
        bounds = np.linspace(0, batch, self.threads + 1).astype(int)
        futures = [self._pool.submit(work, int(lo), int(hi), self._workers[t])
                   for t, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])) if hi > lo]
        for f in futures:
            f.result()

    def _host(self, step: bool):
        m, idx, nsub, block = self.model, self.idx, self.n_substeps, self.block_gripper

        def host(qpos, qvel, warm, mocap_pos, mocap_quat, ctrl):
            shape = qpos.shape[:-1]
            n = int(np.prod(shape, dtype=int))
            arrays = [np.asarray(a, np.float64).reshape(n, a.shape[-1])
                      for a in (qpos, qvel, warm, mocap_pos, mocap_quat, ctrl)]
            qpos, qvel, warm, mocap_pos, mocap_quat, ctrl = arrays
            out_q, out_v, out_w = np.empty_like(qpos), np.empty_like(qvel), np.empty_like(warm)
            out_r = np.empty((n, READOUT_WIDTH))

            def work(lo, hi, worker):
                d, jacp, jacr = worker
                for i in range(lo, hi):
                    d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = qpos[i], qvel[i], warm[i]
                    if step:
                        d.mocap_pos[0], d.mocap_quat[0] = mocap_pos[i], mocap_quat[i]
                        d.ctrl[:] = ctrl[i]
                        mujoco.mj_step(m, d, nsub)
                        if block:
                            d.qpos[idx.finger_qpos] = 0.0
                            mujoco.mj_forward(m, d)
                    else:
                        mujoco.mj_forward(m, d)
                    out_q[i], out_v[i], out_w[i] = d.qpos, d.qvel, d.qacc_warmstart
                    mujoco_readout(m, d, idx, out_r[i], jacp, jacr)

            with self._busy:
                self._run(work, n)
            f32 = np.float32
            return (out_q.reshape(*shape, -1).astype(f32), out_v.reshape(*shape, -1).astype(f32),
                    out_w.reshape(*shape, -1).astype(f32), out_r.reshape(*shape, -1).astype(f32))

        return host

    # --- traced side -------------------------------------------------------------------------------
    def _call(self, state: PhysicsState, mocap_pos, mocap_quat, ctrl, step: bool):
        m = self.model
        f = jnp.float32
        result = (jax.ShapeDtypeStruct((m.nq,), f), jax.ShapeDtypeStruct((m.nv,), f),
                  jax.ShapeDtypeStruct((m.nv,), f), jax.ShapeDtypeStruct((READOUT_WIDTH,), f))
        args = [jnp.asarray(a, f) for a in (state.qpos, state.qvel, state.qacc_warmstart, mocap_pos, mocap_quat, ctrl)]
        if self.call == "ffi":
            q, v, w, r = host_ffi.call(self._targets[step], result, *args)
        else:
            q, v, w, r = jax.pure_callback(self._host(step), result, *args, vmap_method="broadcast_all")
        return PhysicsState(q, v, w), split_readout(r)

    def forward(self, state: PhysicsState) -> tuple[PhysicsState, Readout]:
        m = self.model
        z = jnp.zeros
        return self._call(state, z(3), z(4).at[0].set(1.0), z(m.nu), step=False)

    def step(self, state: PhysicsState, mocap_pos, mocap_quat, ctrl) -> tuple[PhysicsState, Readout]:
        return self._call(state, mocap_pos, mocap_quat, ctrl, step=True)


def chunked_vmap(fn: Callable, chunk: int, devices: int = 1, trace_once: bool = True, x64: bool = False) -> Callable:
    """`fn` (one env) whose batching rule runs the batch as `lax.map` over chunks of `chunk` envs; with
    `devices` > 1 the batch is first split evenly over the first `devices` local JAX devices by
    `shard_map`, each running its share in chunks (on XLA:CPU, split into one device per core by
    `envs.fetch.xla_flags.request_cpu_devices`, the shares run on the cores in parallel). `trace_once=False`
    traces `fn` for the primal and again for the batch, as before 2026-12-16 (`jaxphase bench mjx-trace`).
    `x64`: `fn` computes in float64 inside (float32 in and out): each device's share then runs as one opaque
    primitive, traced and lowered under `jax.enable_x64` (`envs.fetch.local_x64.float64_call`), in the same
    chunks; with `trace_once` its lowering batches the jaxpr traced for its output types instead of tracing
    `fn` again."""

    traced = {}  # fn's jaxpr per input types: traced once, for the env and again for the batch rule

    def one_env(example, batched: int = 0) -> Callable:
        """fn for one env of `example`'s types (less a leading batch axis if `batched`), run as its jaxpr:
        `custom_vmap` traces its primal even where only the batch rule runs, and the second trace of MJX's
        step cost about 3 of its 15 s of tracing (Slide, batch 64: `jaxphase bench mjx-trace`). `fn`
        must not close over traced values: its jaxpr is kept for later calls."""
        if not trace_once:
            return fn
        flat, tree = jax.tree.flatten(example)
        key = (tree, tuple((a.shape[batched:], jnp.dtype(a.dtype), jax.typeof(a).weak_type) for a in flat),
               jax.config.jax_enable_x64)
        if key not in traced:
            specs = [jax.ShapeDtypeStruct(shape, dtype, weak_type=weak) for shape, dtype, weak in key[1]]
            jaxpr, out_shape = jax.make_jaxpr(lambda *f: fn(*jax.tree.unflatten(tree, f)), return_shape=True)(*specs)
            traced[key] = jaxpr, jax.tree.structure(out_shape)
        jaxpr, out_tree = traced[key]
        return lambda *args: jax.tree.unflatten(out_tree, jaxpr_as_fun(jaxpr)(*jax.tree.leaves(args)))

    def pad_to(a, n):
        extra = n - a.shape[0]
        return jnp.concatenate([a, jnp.repeat(a[:1], extra, 0)]) if extra else a

    def in_chunks(many: Callable, args):
        """`many` (a batch of at most `chunk` envs) over a batch of any size, as `lax.map` over chunks."""
        size = jax.tree.leaves(args)[0].shape[0]
        if size <= chunk:
            return many(*args)
        n_chunks = -(-size // chunk)
        xs = jax.tree.map(lambda a: pad_to(a, n_chunks * chunk).reshape(n_chunks, chunk, *a.shape[1:]), args)
        out = jax.lax.map(lambda xs: many(*xs), xs)
        return jax.tree.map(lambda a: a.reshape(n_chunks * chunk, *a.shape[2:])[:size], out)

    if x64:
        # fn's float64 operations must never be re-bound outside x64 (envs.fetch.local_x64): one opaque primitive
        # per device share, whose lowering runs the chunks; the device split stays outside it (shard_map cannot be
        # lowered inside a primitive's lowering)
        from envs.fetch.local_x64 import float64_call

        # the primitive's output types trace `fn` for one env (under x64); with trace_once its lowering batches
        # that jaxpr rather than tracing fn again: MJX's Python runs once a program (docs/benchmarks.md)
        one_x64 = (lambda *args: one_env(args)(*args)) if trace_once else fn
        opaque = float64_call(one_x64, lambda *args: in_chunks(jax.vmap(one_x64), args))
        per_env, per_device = opaque, jax.vmap(opaque)
    else:
        per_env = lambda *args: one_env(args)(*args)  # noqa: E731
        per_device = lambda *args: in_chunks(jax.vmap(one_env(args, batched=1)), args)  # noqa: E731

    @jax.custom_batching.custom_vmap
    def one(*args):
        return per_env(*args)

    @one.def_vmap
    def batched(axis_size, in_batched, *args):
        args = jax.tree.map(lambda a, b: a if b else jnp.broadcast_to(a, (axis_size, *a.shape)),
                            tuple(args), tuple(in_batched))
        if devices > 1 and axis_size > 1:
            from jax.sharding import Mesh, PartitionSpec

            mesh = Mesh(np.asarray(jax.local_devices()[:devices]), ("envs",))
            padded = -(-axis_size // devices) * devices
            args = jax.tree.map(lambda a: pad_to(a, padded), args)
            # check_vma=False: MJX's solver has lax.cond branches that return unsharded constants
            sharded = jax.shard_map(per_device, mesh=mesh, in_specs=PartitionSpec("envs"),
                                    out_specs=PartitionSpec("envs"), check_vma=False)
            out = jax.tree.map(lambda a: a[:axis_size], sharded(*args))
        else:
            out = per_device(*args)
        return out, jax.tree.map(lambda _: True, out)

    return one


PRECISIONS = ("float32", "float64")


class MjxPhysics:
    """MJX in the traced program, the batch chunked under vmap and, with `devices` != 1, split over local JAX
    devices (0: auto, all of them on CPU, one on an accelerator). `precision="float64"` steps the physics in
    float64 inside each env step (one opaque primitive traced and lowered under `jax.enable_x64`:
    `envs.fetch.local_x64`; the rest of the program stays float32) and rounds the state to float32 between
    env steps, as the MuJoCo C backend does."""

    name = "mjx"

    def __init__(self, model: mujoco.MjModel, n_substeps: int, block_gripper: bool, chunk: int = 64,
                 c_equality: bool = True, devices: int = 1, *, precision: str = "float32",
                 trace_once: bool = True, share_kinematics: bool = True):
        if precision not in PRECISIONS:
            raise ValueError(f"fetch mjx_precision={precision!r}: allowed values are {list(PRECISIONS)}")
        with contextlib.redirect_stdout(io.StringIO()):  # "Failed to import warp" on CPU
            from mujoco import mjx
            from mujoco.mjx._src import support
        from envs.fetch import mjx_colliders, mjx_step
        mjx_colliders.register()  # Slide's puck and the fingers' margin (envs/fetch/model.py, edits 1 and 6)
        self._mjx, self._support = mjx, support
        # MuJoCo C's equality rows (see envs/fetch/mjx_step.py); False gives plain mjx.step, for comparison
        self._substep = mjx_step.make_step(model) if c_equality else mjx.step
        # trace_once / share_kinematics False: the step program as before 2026-12-16, for
        # `jaxphase bench mjx-trace` (the same arithmetic; see chunked_vmap and _step_one)
        self._share_kinematics = share_kinematics and c_equality
        self.model = model
        self.n_substeps = n_substeps
        self.block_gripper = block_gripper
        self.chunk = chunk
        self.idx = _Indices(model)
        self.precision = precision
        with jax.enable_x64(True) if precision == "float64" else contextlib.nullcontext():
            self.mx = mjx.put_model(model)
        available = jax.local_device_count()
        if devices > available:
            raise ValueError(f"fetch mjx_devices={devices}: only {available} local JAX device(s); on CPU set "
                             f"JAXPHASE_CPU_DEVICES={devices} before JAX starts (envs.fetch.xla_flags)")
        # auto: the CPU's devices exist to be used together; accelerators are left to the trainer
        self.devices = devices or (available if jax.default_backend() == "cpu" else 1)
        x64 = precision == "float64"
        self._step = chunked_vmap(self._in_precision(self._step_one), chunk, self.devices, trace_once, x64)
        self._forward = chunked_vmap(self._in_precision(self._forward_one), chunk, self.devices, trace_once, x64)

    def _in_precision(self, fn: Callable) -> Callable:
        """fn with its float inputs cast to the physics' precision and its outputs back to the state's dtype
        (float32, unless x64 is on globally)."""
        if self.precision == "float32":
            return fn

        def cast(tree, dtype):
            return jax.tree.map(lambda a: a.astype(dtype) if jnp.issubdtype(a.dtype, jnp.floating) else a, tree)

        def in_float64(state, *args):
            dtype = state.qpos.dtype
            with jax.enable_x64(True):
                return cast(fn(*cast((state, *args), jnp.float64)), dtype)

        return in_float64

    def _data(self, state: PhysicsState):
        d = self._mjx.make_data(self.mx)
        return d.replace(qpos=state.qpos, qvel=state.qvel, qacc_warmstart=state.qacc_warmstart)

    def _readout(self, d) -> tuple[PhysicsState, jax.Array]:
        idx, mx = self.idx, self.mx
        jacp_g, _ = self._support.jac(mx, d, d.site_xpos[idx.grip_site], mx.site_bodyid[idx.grip_site])
        jacp_o, jacr_o = self._support.jac(mx, d, d.site_xpos[idx.object_site], mx.site_bodyid[idx.object_site])
        flat = jnp.concatenate([
            d.site_xpos[idx.grip_site], d.site_xpos[idx.object_site], d.site_xmat[idx.object_site].reshape(-1),
            d.qvel @ jacp_g, d.qvel @ jacp_o, d.qvel @ jacr_o,
            d.xpos[idx.gripper_body], d.xquat[idx.gripper_body],
        ])
        return PhysicsState(d.qpos, d.qvel, d.qacc_warmstart), flat

    def _kinematics(self, d):
        """What the readout needs (site and body poses, subtree COMs and cdof for the Jacobians): the
        start of `mj_forward`. The rest of a forward pass changes neither the readout nor the carried
        (qpos, qvel, qacc_warmstart), so it is skipped (less to compile and run)."""
        from envs.fetch import mjx_step

        return mjx_step.kinematics(self.mx, d)

    def _forward_one(self, state: PhysicsState):
        return self._readout(self._kinematics(self._data(state)))

    def _step_one(self, state: PhysicsState, mocap_pos, mocap_quat, ctrl):
        d = self._data(state).replace(mocap_pos=mocap_pos[None], mocap_quat=mocap_quat[None], ctrl=ctrl)
        n = self.n_substeps
        if not self.block_gripper:
            return self._readout(jax.lax.fori_loop(0, n, lambda _, d: self._substep(self.mx, d), d))
        if not self._share_kinematics:
            d = jax.lax.fori_loop(0, n, lambda _, d: self._substep(self.mx, d), d)
            return self._readout(self._kinematics(d.replace(qpos=d.qpos.at[self.idx.finger_qpos].set(0.0))))

        # Blocked fingers (gymnasium: qpos set to 0 after the substeps, then mj_forward): the readout needs the
        # kinematics of that qpos. The loop runs n + 1 times, each starting with the kinematics, and the last
        # stops there: one copy of MJX's kinematics in the program (it was a quarter of Slide's step program).
        def substep(i, d):
            last = i == n
            d = d.replace(qpos=jnp.where(last, d.qpos.at[self.idx.finger_qpos].set(0.0), d.qpos))
            d = self._kinematics(d)
            return jax.lax.cond(last, lambda d: d, lambda d: self._substep(self.mx, d, kinematics_done=True), d)

        return self._readout(jax.lax.fori_loop(0, n + 1, substep, d))

    def forward(self, state: PhysicsState) -> tuple[PhysicsState, Readout]:
        s, flat = self._forward(state)
        return s, split_readout(flat)

    def step(self, state: PhysicsState, mocap_pos, mocap_quat, ctrl) -> tuple[PhysicsState, Readout]:
        s, flat = self._step(state, mocap_pos, mocap_quat, ctrl)
        return s, split_readout(flat)
