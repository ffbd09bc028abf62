"""MJX's batch split over JAX devices (`FetchConfig.mjx_devices`, `JAXPHASE_CPU_DEVICES`).

XLA reads the host device count once per process, so the checks run in a fresh Python process started with
JAXPHASE_CPU_DEVICES=2; it prints one JSON object that the tests below read. The mechanism is checked here on
a cheap function; the sharded Fetch MJX env itself is checked against MuJoCo C and gymnasium by
tests/test_fetch_parity.py, whose MJX batches run in such a child process (tests/fetch_support.py).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

CHILD = r"""
import json, os
import envs.fetch  # applies JAXPHASE_CPU_DEVICES before JAX starts
import jax, jax.numpy as jnp, numpy as np
from envs.fetch import make_fetch
from envs.fetch.physics import chunked_vmap

out = {"devices": jax.device_count(), "xla_flags": os.environ.get("XLA_FLAGS", "")}

# the mechanism on a cheap function: batch 7 over 2 devices in chunks of 3 pads both ways
fn = lambda x, y: (jnp.sin(x) * y, x.sum())
x = jnp.arange(7 * 5, dtype=jnp.float32).reshape(7, 5) / 10
y = jnp.linspace(0.0, 1.0, 7)
split = jax.jit(jax.vmap(chunked_vmap(fn, chunk=3, devices=2)))(x, y)
plain = jax.vmap(fn)(x, y)
out["cheap_equal"] = all(bool(jnp.array_equal(a, b)) for a, b in zip(split, plain))
out["cheap_device_set"] = len(split[0].sharding.device_set)
nested = jax.jit(jax.vmap(jax.vmap(chunked_vmap(fn, chunk=3, devices=2))))(jnp.stack([x, 2 * x]), jnp.stack([y, y]))
out["nested_equal"] = all(bool(jnp.array_equal(a, b)) for a, b in
                          zip(nested, jax.vmap(jax.vmap(fn))(jnp.stack([x, 2 * x]), jnp.stack([y, y]))))

# custom_vmap traces its function for one env even where only the batch rule runs: that trace is reused
traces = []
def counted(x, y):
    traces.append(1)
    return fn(x, y)
once = jax.jit(jax.vmap(chunked_vmap(counted, chunk=3, devices=2)))(x, y)
out["traces_once"], traces[:] = len(traces), []
jax.jit(jax.vmap(chunked_vmap(counted, chunk=3, devices=2, trace_once=False)))(x, y)
out["traces_twice"] = len(traces)
out["once_equal"] = all(bool(jnp.array_equal(a, b)) for a, b in zip(once, plain))
single = jax.jit(chunked_vmap(fn, chunk=3, devices=2))(x[2], y[2])
out["single_equal"] = all(bool(jnp.array_equal(a, b)) for a, b in zip(single, fn(x[2], y[2])))

# x64 (the float64 physics): the same split with a float64 function, under vmap(scan(vmap)) as the trainer runs
# it; a plain local enable_x64 fails there (envs/fetch/local_x64.py), so the references are one device and NumPy
def wide(x, y):
    with jax.enable_x64(True):
        wide = 1.0 + x.astype(jnp.float64) * 1e-12  # differences below float32's resolution
        z = jnp.sin(x.astype(jnp.float64)) * y.astype(jnp.float64) + 0.1 * jnp.argmax(wide * y.astype(jnp.float64))
        return z.astype(jnp.float32), x[0]
def rollout(f):
    def run(x, y):
        return jax.lax.scan(lambda c, _: (c + 1.0, jax.vmap(f)(x, y + c)), jnp.float32(0.0), None, length=2)[1]
    return jax.jit(jax.vmap(run))(jnp.stack([x, 2 * x]), jnp.stack([y, y]))
split64 = rollout(chunked_vmap(wide, chunk=3, devices=2, x64=True))
one64 = rollout(chunked_vmap(wide, chunk=3, devices=1, x64=True))
out["x64_equal"] = all(bool(jnp.array_equal(a, b)) for a, b in zip(split64, one64))
xs, ys = np.stack([x, 2 * x]).astype(np.float64), np.asarray(y, np.float64)
def reference(c):  # float64 NumPy; argmax over 1 + x 1e-12, which float32 would see as ties (index 0)
    yc = ys[None, :, None] + c
    return np.sin(xs) * yc + 0.1 * np.argmax((1.0 + xs * 1e-12) * yc, -1)[..., None]
ref = np.stack([reference(c) for c in (0.0, 1.0)], 1)
out["x64_vs_numpy"] = float(np.abs(np.asarray(split64[0], np.float64) - ref).max())
out["x64_device_set"] = len(split64[0].sharding.device_set)
out["x64_dtypes"] = [str(a.dtype) for a in split64]
# x64 traces once too: the primitive's output types trace the function, its lowering batches that jaxpr
def counted_wide(x, y):
    traces.append(1)
    return wide(x, y)
traces[:] = []
once64 = jax.jit(jax.vmap(chunked_vmap(counted_wide, chunk=3, devices=2, x64=True)))(x, y)
out["x64_traces_once"], traces[:] = len(traces), []
twice64 = jax.jit(jax.vmap(chunked_vmap(counted_wide, chunk=3, devices=2, x64=True, trace_once=False)))(x, y)
out["x64_traces_twice"] = len(traces)
out["x64_once_equal"] = all(bool(jnp.array_equal(a, b)) for a, b in zip(once64, twice64))

out["physics_devices_auto"] = make_fetch("pick-and-place", backend="mjx").physics.devices
out["physics_devices_1"] = make_fetch("pick-and-place", backend="mjx", mjx_devices=1).physics.devices
try:
    make_fetch("pick-and-place", backend="mjx", mjx_devices=3)
    out["too_many"] = ""
except ValueError as e:
    out["too_many"] = str(e)
print("RESULT " + json.dumps(out))
"""


@pytest.fixture(scope="module")
def child() -> dict:
    env = {**os.environ, "JAXPHASE_CPU_DEVICES": "2"}
    env.pop("XLA_FLAGS", None)
    proc = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True, env=env, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")][-1]
    return json.loads(line.removeprefix("RESULT "))


def test_cpu_devices_env_var_splits_the_cpu_before_jax_starts(child):
    assert child["devices"] == 2
    assert "--xla_force_host_platform_device_count=2" in child["xla_flags"].split()
    assert "--xla_cpu_use_fusion_emitters=false" in child["xla_flags"].split()


def test_chunked_vmap_over_two_devices_is_exact_with_padding_and_nesting(child):
    assert child["cheap_equal"] and child["nested_equal"]
    assert child["cheap_device_set"] == 2


def test_chunked_vmap_of_a_float64_function_over_two_devices_under_the_trainers_transformations(child):
    """x64=True (the MJX physics in float64) under vmap(scan(vmap(.))): split over both devices, exactly the
    one-device values, NumPy's float64 values rounded to float32, float32 out."""
    assert child["x64_equal"] and child["x64_device_set"] == 2
    assert child["x64_vs_numpy"] < 1e-6, child["x64_vs_numpy"]
    assert child["x64_dtypes"] == ["float32", "float32"]


def test_chunked_vmap_traces_its_function_once(child):
    """One trace serves both custom_vmap's primal and the batch rule (before: two; the second cost Slide's
    MJX step about 3 s of tracing, `jaxphase bench mjx-trace`); unbatched calls give the function's own
    values."""
    assert child["traces_once"] == 1 and child["traces_twice"] == 2
    assert child["once_equal"] and child["single_equal"]
    # x64 (the float64 physics): its output types and its lowering, once (before 2026-12-25: twice), same values
    assert child["x64_traces_once"] == 1 and child["x64_traces_twice"] == 2 and child["x64_once_equal"]


def test_mjx_devices_auto_uses_every_cpu_device_and_rejects_too_many(child):
    assert child["physics_devices_auto"] == 2 and child["physics_devices_1"] == 1
    assert "mjx_devices=3" in child["too_many"] and "JAXPHASE_CPU_DEVICES" in child["too_many"]


def test_bad_cpu_devices_value_is_a_clear_error():
    env = {**os.environ, "JAXPHASE_CPU_DEVICES": "two"}
    proc = subprocess.run([sys.executable, "-c", "import envs.fetch"], capture_output=True, text=True, env=env)
    assert proc.returncode != 0
    assert "JAXPHASE_CPU_DEVICES='two'" in proc.stderr and "integers >= 1" in proc.stderr


def test_mjx_devices_config_is_validated():
    from envs.fetch.config import FetchConfig

    for bad in (-1, True, 1.5, "2"):
        with pytest.raises(ValueError, match=r"mjx_devices=.*allowed values are integers >= 0"):
            FetchConfig(mjx_devices=bad)
    assert FetchConfig(mjx_devices=np.int64(2)).mjx_devices == 2
    assert FetchConfig().mjx_devices == 0  # auto
