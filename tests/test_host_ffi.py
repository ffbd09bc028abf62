"""envs.host_ffi and the MuJoCo C backend called through it: same numbers as jax.pure_callback, errors that
reach the caller, and programs that JAX's persistent compilation cache stores (pure_callback's never are)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jax
import jax.numpy as jnp

from conftest import plain_env
from envs import host_ffi
from envs.fetch.config import FetchConfig
from envs.fetch.env import Fetch
from envs.fetch.model import build_model
from envs.fetch.physics import MujocoPhysics, model_digest

REPO = Path(__file__).resolve().parents[1]


def _affine(args, rets):
    x, y = args
    rets[0][...] = 2.0 * x + y


host_ffi.register("jaxphase_test_affine", _affine)


def _affine_call(x, y):
    return host_ffi.call("jaxphase_test_affine", [jax.ShapeDtypeStruct(x.shape, jnp.float32)], x, y)[0]


def test_the_installed_jaxlib_has_the_ffi_api_the_structs_copy():
    assert host_ffi.available()


def test_a_handler_gets_the_whole_batch_of_a_nested_vmap_in_one_call():
    calls = []

    def record(args, rets):
        calls.append(args[0].shape)
        rets[0][...] = np.sin(args[0])

    host_ffi.register("jaxphase_test_record", record)

    def one(v):
        return host_ffi.call("jaxphase_test_record", [jax.ShapeDtypeStruct(v.shape, jnp.float32)], v)[0]

    x = jnp.arange(24, dtype=jnp.float32).reshape(2, 3, 4)
    out = jax.jit(jax.vmap(jax.vmap(one)))(x)
    np.testing.assert_array_equal(np.asarray(out), np.sin(np.asarray(x)))
    assert calls == [(2, 3, 4)]
    x, y = jnp.ones((5, 2), jnp.float32), jnp.full((2,), 3.0, jnp.float32)
    np.testing.assert_array_equal(np.asarray(jax.jit(jax.vmap(_affine_call, in_axes=(0, None)))(x, y)), 5.0)


def test_an_exception_in_the_handler_reaches_the_caller_with_its_message_and_the_process_goes_on():
    def broken(args, rets):
        raise ValueError("qpos is not finite")

    host_ffi.register("jaxphase_test_broken", broken)
    x = jnp.ones(3, jnp.float32)
    with pytest.raises(Exception, match="jaxphase_test_broken: ValueError: qpos is not finite"):
        jax.jit(lambda v: host_ffi.call("jaxphase_test_broken", [jax.ShapeDtypeStruct((3,), jnp.float32)], v)[0])(
            x).block_until_ready()
    with pytest.raises(Exception, match="float32 buffers only"):
        jax.jit(_affine_call)(x, jnp.ones(3, jnp.int32)).block_until_ready()
    np.testing.assert_array_equal(np.asarray(jax.jit(_affine_call)(x, x)), 3.0)


def test_one_name_stands_for_one_function():
    host_ffi.register("jaxphase_test_affine", lambda args, rets: None)  # ignored: the name is taken
    np.testing.assert_array_equal(np.asarray(jax.jit(_affine_call)(jnp.ones(2), jnp.ones(2))), 3.0)


def test_target_names_follow_the_model_and_the_settings_that_change_a_step():
    pick, slide = build_model("pick-and-place"), build_model("slide")
    assert model_digest(pick) == model_digest(build_model("pick-and-place")) != model_digest(slide)
    a = MujocoPhysics(pick, 20, False, threads=2)._targets
    assert a == MujocoPhysics(build_model("pick-and-place"), 20, False, threads=2)._targets
    assert a[True] != a[False]
    for other in (MujocoPhysics(slide, 20, True, threads=2), MujocoPhysics(pick, 10, False, threads=2),
                  MujocoPhysics(pick, 20, True, threads=2), MujocoPhysics(pick, 20, False, threads=1)):
        assert not set(other._targets.values()) & set(a.values())
    with pytest.raises(ValueError, match=r"call='c': allowed values are \['ffi', 'callback'\]"):
        MujocoPhysics(pick, 20, False, call="c")


def _episode_program(env: Fetch, n: int = 6, steps: int = 8):
    def run(keys):
        state = jax.vmap(env.reset)(keys)

        def body(s, t):
            a = jnp.sin(t + jnp.arange(4.0) + jnp.arange(n)[:, None])
            s = jax.vmap(env.step)(s, a)
            return s, (s.obs, s.reward)

        return jax.lax.scan(body, state, jnp.arange(steps, dtype=jnp.float32))[1]

    return jax.jit(run)


@pytest.mark.parametrize("task", ("pick-and-place", "slide"))
def test_the_ffi_call_steps_mujoco_c_exactly_as_the_callback(task):
    ffi = Fetch(FetchConfig(task=task, backend="mujoco"))
    callback = Fetch(FetchConfig(task=task, backend="mujoco"))
    callback.physics = MujocoPhysics(callback.model, callback.task.n_substeps, callback.task.block_gripper,
                                     call="callback")
    assert (ffi.physics.call, callback.physics.call) == ("ffi", "callback")
    keys = jax.random.split(jax.random.PRNGKey(3), 6)
    for ours, theirs in zip(_episode_program(ffi)(keys), _episode_program(callback)(keys)):
        np.testing.assert_array_equal(np.asarray(ours), np.asarray(theirs))


_CHILD = """
import json, logging, sys
sys.path[:0] = [{repo!r}, {tests!r}]
import jax, jax.numpy as jnp
from envs.fetch.config import FetchConfig
from envs.fetch.env import Fetch
from envs.fetch.physics import MujocoPhysics
import test_host_ffi as t
seen = []
class Log(logging.Handler):
    def emit(self, record):
        seen.append(record.getMessage())
logging.getLogger("jax._src.compiler").addHandler(Log())
logging.getLogger("jax._src.compiler").setLevel(logging.DEBUG)
env = Fetch(FetchConfig(task="slide", backend="mujoco"))
if sys.argv[1] == "callback":
    env.physics = MujocoPhysics(env.model, env.task.n_substeps, env.task.block_gripper, call="callback")
obs, _ = t._episode_program(env)(jax.random.split(jax.random.PRNGKey(3), 6))
print(json.dumps({{"hits": sum("cache hit" in m for m in seen), "checksum": float(obs.sum())}}))
"""


def _child(call: str, cache: Path) -> dict:
    env = plain_env(dict(os.environ))
    env.update(JAX_COMPILATION_CACHE_DIR=str(cache), JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS="0",
               JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES="0")
    code = _CHILD.format(repo=str(REPO), tests=str(REPO / "tests"))
    done = subprocess.run([sys.executable, "-c", code, call], env=env, capture_output=True, text=True, cwd=REPO,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_fetch_mujoco_program_compiled_in_one_process_is_found_in_the_cache_by_the_next(tmp_path):
    """The reason for the FFI call: the second process loads the episode program instead of compiling it."""
    first, second = _child("ffi", tmp_path / "ffi"), _child("ffi", tmp_path / "ffi")
    assert first["hits"] == 0 and second["hits"] >= 1
    assert first["checksum"] == second["checksum"]
    again = [_child("callback", tmp_path / "callback") for _ in range(2)]
    assert again[1]["checksum"] == first["checksum"]
    # the callback's program: never written, so never found (its small helper programs are)
    assert any(n.startswith("jit_run") for n in os.listdir(tmp_path / "ffi"))
    assert not any(n.startswith("jit_run") for n in os.listdir(tmp_path / "callback"))


_TWO_DEVICES = """
import json, sys
sys.path[:0] = [{repo!r}, {tests!r}]
import envs.fetch  # applies JAXPHASE_CPU_DEVICES before JAX starts
import jax, numpy as np
from envs.fetch.config import FetchConfig
from envs.fetch.env import Fetch
from envs.fetch.physics import MujocoPhysics
import test_host_ffi as t
keys = jax.random.split(jax.random.PRNGKey(1), 12).reshape(2, 6, 2)
out = {{}}
for call in ("ffi", "callback"):
    env = Fetch(FetchConfig(task="pick-and-place", backend="mujoco"))
    env.physics = MujocoPhysics(env.model, env.task.n_substeps, env.task.block_gripper, call=call)
    obs = jax.pmap(t._episode_program(env))(keys)[0]
    out[call] = np.asarray(obs).tolist()
print(json.dumps({{"devices": jax.device_count(), "equal": out["ffi"] == out["callback"]}}))
"""


def test_two_devices_stepping_one_mujoco_backend_at_once_do_not_crash_it():
    """Under pmap (or shard_map) XLA calls the physics from one thread per device at the same time; two batches
    on the workers' MjData at once crashed the process (a segmentation fault, seen with the callback)."""
    env = plain_env(dict(os.environ))
    env["JAXPHASE_CPU_DEVICES"] = "2"
    code = _TWO_DEVICES.format(repo=str(REPO), tests=str(REPO / "tests"))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=REPO,
                          timeout=300)
    assert done.returncode == 0, (done.returncode, done.stderr[-3000:])
    assert json.loads(done.stdout.strip().splitlines()[-1]) == {"devices": 2, "equal": True}
