"""Can a host function reach XLA:CPU so that JAX's persistent compilation cache stores the program?

Why: the Fetch envs' MuJoCo C backend calls its physics through `jax.pure_callback`, and JAX never writes an
executable with host callbacks to its persistent cache, so every process compiles those programs again (the
test suite's Fetch tests, and every user's restart). This probe registers a Python function as a typed XLA FFI
handler through ctypes alone (no compiler, no C extension: the call frame's structs from
`jax.ffi.include_dir()`/xla/ffi/api/c_api.h, FFI API 0.3), calls it under a nested `vmap` with
`vmap_method="broadcast_all"` (one call with the whole batch, whose dims the buffers carry), and runs twice in
fresh processes over one empty cache directory: the second run should find the program in the cache. The same
function through `jax.pure_callback` (`via_callback`) is compiled beside it: its program should never be cached.

    python benchmarks/pilots/ffi_cache_probe.py

Numbers: docs/benchmarks.md, "A later session of 2026-12-25".
"""

from __future__ import annotations

import ctypes as C
import os
import subprocess
import sys
import tempfile
import time


class _ExtBase(C.Structure):
    pass


_ExtBase._fields_ = [("struct_size", C.c_size_t), ("type", C.c_int), ("next", C.POINTER(_ExtBase))]


class _ApiVersion(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.c_void_p), ("major", C.c_int),
                ("minor", C.c_int)]


class _Metadata(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("api_version", _ApiVersion), ("traits", C.c_uint32),
                ("state_type_id", C.c_int64)]


class _MetadataExt(C.Structure):
    _fields_ = [("base", _ExtBase), ("metadata", C.POINTER(_Metadata))]


class _Buffer(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.c_void_p), ("dtype", C.c_int),
                ("data", C.c_void_p), ("rank", C.c_int64), ("dims", C.POINTER(C.c_int64))]


class _Span(C.Structure):  # XLA_FFI_Args, XLA_FFI_Rets and XLA_FFI_Attrs share this head
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.c_void_p), ("size", C.c_int64),
                ("types", C.c_void_p), ("ptrs", C.POINTER(C.c_void_p))]


class _CallFrame(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.POINTER(_ExtBase)), ("api", C.c_void_p),
                ("ctx", C.c_void_p), ("stage", C.c_int), ("args", _Span), ("rets", _Span), ("attrs", _Span),
                ("future", C.c_void_p)]


_METADATA, _EXECUTE = 1, 3  # XLA_FFI_Extension_Metadata, XLA_FFI_ExecutionStage_EXECUTE
_HANDLER = C.CFUNCTYPE(C.c_void_p, C.POINTER(_CallFrame))


def _float32_view(buffer_ptr):
    import numpy as np

    b = C.cast(buffer_ptr, C.POINTER(_Buffer)).contents
    shape = tuple(b.dims[i] for i in range(b.rank))
    size = int(np.prod(shape)) if shape else 1
    return np.ctypeslib.as_array(C.cast(b.data, C.POINTER(C.c_float)), (size,)).reshape(shape)


def run_once() -> None:
    import jax
    import jax.numpy as jnp
    import numpy as np

    calls = []

    @_HANDLER
    def handler(frame_ptr):
        frame = frame_ptr.contents
        if frame.extension_start and frame.extension_start.contents.type == _METADATA:
            meta = C.cast(frame.extension_start, C.POINTER(_MetadataExt)).contents.metadata.contents
            meta.api_version.major, meta.api_version.minor, meta.traits = 0, 3, 0
            return None
        if frame.stage == _EXECUTE:
            x, out = _float32_view(frame.args.ptrs[0]), _float32_view(frame.rets.ptrs[0])
            out[...] = np.sin(x) * 2.0
            calls.append(x.shape)
        return None

    capsule_new = C.pythonapi.PyCapsule_New
    capsule_new.restype = C.py_object
    capsule_new.argtypes = (C.c_void_p, C.c_char_p, C.c_void_p)
    jax.ffi.register_ffi_target("jaxphase_ffi_probe", capsule_new(C.cast(handler, C.c_void_p).value, None, None),
                                platform="cpu", api_version=1)

    def one(v):  # one env's (4,) vector
        return jax.ffi.ffi_call("jaxphase_ffi_probe", jax.ShapeDtypeStruct(v.shape, jnp.float32),
                                vmap_method="broadcast_all")(v) + 1.0

    x = jnp.arange(24, dtype=jnp.float32).reshape(2, 3, 4)
    start = time.perf_counter()
    y = np.asarray(jax.jit(jax.vmap(jax.vmap(one)))(x))
    took = time.perf_counter() - start
    ok = np.allclose(y, np.sin(np.asarray(x)) * 2.0 + 1.0)
    print(f"result correct: {ok}; handler calls (batch shapes): {calls}; compile + first call {took:.3f} s")

    def via_callback(v):  # the same function through jax.pure_callback, as the MuJoCo C backend calls today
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
