"""Can a host function reach XLA:CPU so that JAX's persistent compilation cache stores the program?

Why: the Fetch envs' MuJoCo C backend called its physics through `jax.pure_callback`, and JAX never writes an
executable with host callbacks to its persistent cache, so every process compiled those programs again (the
test suite's Fetch tests, and every user's restart). This probe registers a Python function as a typed XLA FFI
handler through ctypes alone (no compiler, no C extension: the call frame's structs from
`jax.ffi.include_dir()`/xla/ffi/api/c_api.h, FFI API 0.3; first written here, since 2026-12-25 the shipped
`envs.host_ffi`, which this probe now calls), calls it under a nested `vmap` with
`vmap_method="broadcast_all"` (one call with the whole batch, whose dims the buffers carry), and runs twice in
fresh processes over one empty cache directory: the second run should find the program in the cache. The same
function through `jax.pure_callback` (`via_callback`) is compiled beside it: its program should never be cached.

    python benchmarks/pilots/ffi_cache_probe.py

Numbers: docs/benchmarks.md, "A later session of 2026-12-25".
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time


def run_once() -> None:
    import jax
    import jax.numpy as jnp
    import numpy as np

    from envs import host_ffi

    calls = []

    def sine(args, rets):
        calls.append(args[0].shape)
        rets[0][...] = np.sin(args[0]) * 2.0

    host_ffi.register("jaxphase_ffi_probe", sine)

    def one(v):  # one env's (4,) vector
        return host_ffi.call("jaxphase_ffi_probe", [jax.ShapeDtypeStruct(v.shape, jnp.float32)], v)[0] + 1.0

    x = jnp.arange(24, dtype=jnp.float32).reshape(2, 3, 4)
    start = time.perf_counter()
    y = np.asarray(jax.jit(jax.vmap(jax.vmap(one)))(x))
    took = time.perf_counter() - start
    ok = np.allclose(y, np.sin(np.asarray(x)) * 2.0 + 1.0)
    print(f"result correct: {ok}; handler calls (batch shapes): {calls}; compile + first call {took:.3f} s")

    def via_callback(v):  # the same function through jax.pure_callback, as the MuJoCo C backend called it before
        return jax.pure_callback(lambda a: np.sin(a) * 2.0, jax.ShapeDtypeStruct(v.shape, jnp.float32), v,
                                 vmap_method="broadcast_all") + 1.0

    np.testing.assert_allclose(np.asarray(jax.jit(jax.vmap(jax.vmap(via_callback)))(x)), y, rtol=1e-6)


def main() -> int:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "JAX_COMPILATION_CACHE_DIR": cache, "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
               "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0"}
        for run in ("first process (empty cache)", "second process (same cache)"):
            done = subprocess.run([sys.executable, __file__, "--once"], env=env, capture_output=True, text=True)
            print(f"{run}: {done.stdout.strip() or done.stderr.strip()[-500:]}")
            entries = [n for n in os.listdir(cache) if "jit_" in n]
            print(f"  cache entries: {len(entries)} ({', '.join(sorted(n.split('-')[0] for n in entries))})")
            if done.returncode:
                return done.returncode
    return 0


if __name__ == "__main__":
    if sys.argv[1:] == ["--once"]:
        run_once()
    else:
        sys.exit(main())
