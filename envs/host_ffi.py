"""A Python function called from XLA:CPU as a typed FFI handler, so programs that call it are cacheable.

Why: `jax.pure_callback` attaches the Python callable to the compiled executable, and JAX never writes such an
executable to its persistent compilation cache, so every process compiles again every program that steps the
MuJoCo C backend. An FFI custom call names its handler by a string instead; the program's text then depends
only on that name, and the cache stores it like any other program
(benchmarks/pilots/ffi_cache_probe.py measured the difference).

The handler is registered with ctypes alone: no compiler and no C extension. The call frame's structs are
those of `jax.ffi.include_dir()`/xla/ffi/api/c_api.h at FFI API version 0.3, the version of the jaxlib line
pyproject.toml allows. `available()` reads the installed jaxlib's header: callers fall back to
`jax.pure_callback` where its major version is not 0 (a minor version bump keeps the ABI), and each call checks
the version XLA passes in its frame. A Python exception inside the handler is returned to XLA as an FFI
error (XLA_FFI_Error_Create), so JAX raises it with its message instead of reading uninitialised outputs.

Only float32 buffers are passed, any rank (a `vmap` with `vmap_method="broadcast_all"` hands the handler the
whole batch in one call, its leading dims in each buffer). A function must not itself run a JAX program that
calls its own target (the calls of one target take turns).
"""

from __future__ import annotations

import ctypes as C
import functools
import os
import re
import threading
import traceback
from typing import Callable, Sequence

import jax
import numpy as np

API_VERSION = (0, 3)  # XLA_FFI_API_MAJOR, XLA_FFI_API_MINOR of the header these structs copy
_F32 = 11  # XLA_FFI_DataType_F32
_METADATA = 1  # XLA_FFI_Extension_Metadata
_EXECUTE = 3  # XLA_FFI_ExecutionStage_EXECUTE
_INTERNAL = 13  # XLA_FFI_Error_Code_INTERNAL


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


class _ErrorCreateArgs(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.c_void_p), ("message", C.c_char_p),
                ("errc", C.c_int)]


_ERROR_CREATE = C.CFUNCTYPE(C.c_void_p, C.POINTER(_ErrorCreateArgs))


class _Api(C.Structure):  # the head of XLA_FFI_Api: enough to reach XLA_FFI_Error_Create
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.c_void_p), ("api_version", _ApiVersion),
                ("internal_api", C.c_void_p), ("error_create", _ERROR_CREATE)]


class _Buffer(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.c_void_p), ("dtype", C.c_int),
                ("data", C.c_void_p), ("rank", C.c_int64), ("dims", C.POINTER(C.c_int64))]


class _Span(C.Structure):  # XLA_FFI_Args, XLA_FFI_Rets and XLA_FFI_Attrs share this head
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.c_void_p), ("size", C.c_int64),
                ("types", C.c_void_p), ("ptrs", C.POINTER(C.c_void_p))]


class _CallFrame(C.Structure):
    _fields_ = [("struct_size", C.c_size_t), ("extension_start", C.POINTER(_ExtBase)), ("api", C.POINTER(_Api)),
                ("ctx", C.c_void_p), ("stage", C.c_int), ("args", _Span), ("rets", _Span), ("attrs", _Span),
                ("future", C.c_void_p)]


_HANDLER = C.CFUNCTYPE(C.c_void_p, C.POINTER(_CallFrame))
_registered: dict[str, tuple[Callable, object]] = {}  # name -> (function, ctypes handler kept alive)


def _view(buffer_ptr) -> np.ndarray:
    b = C.cast(buffer_ptr, C.POINTER(_Buffer)).contents
    if b.dtype != _F32:
        raise TypeError(f"host FFI handlers take float32 buffers only, got XLA_FFI_DataType {b.dtype}")
    shape = tuple(int(b.dims[i]) for i in range(b.rank))
    size = int(np.prod(shape, dtype=np.int64))
    if size == 0:
        return np.zeros(shape, np.float32)
    return np.ctypeslib.as_array(C.cast(b.data, C.POINTER(C.c_float)), (size,)).reshape(shape)


def _make_handler(name: str, fn: Callable[[Sequence[np.ndarray], Sequence[np.ndarray]], None]):
    # XLA may call one target from several threads at once (one a device under pmap or shard_map); the calls of
    # one target take turns, as its function may keep scratch state (MujocoPhysics: its MjData)
    turn = threading.Lock()

    @_HANDLER
    def handler(frame_ptr):
        frame = frame_ptr.contents
        try:
            if frame.extension_start and frame.extension_start.contents.type == _METADATA:
                meta = C.cast(frame.extension_start, C.POINTER(_MetadataExt)).contents.metadata.contents
                meta.api_version.major, meta.api_version.minor = API_VERSION
                meta.traits = 0
                return None
            if frame.stage != _EXECUTE:
                return None
            api = frame.api.contents.api_version
            if api.major != API_VERSION[0]:
                raise RuntimeError(f"XLA's FFI API is {api.major}.{api.minor}; {name} was written for "
                                   f"{API_VERSION[0]}.{API_VERSION[1]}")
            args = [_view(frame.args.ptrs[i]) for i in range(frame.args.size)]
            rets = [_view(frame.rets.ptrs[i]) for i in range(frame.rets.size)]
            with turn:
                fn(args, rets)
            return None
        except BaseException as err:  # noqa: BLE001  (returned to XLA, which raises it in the caller)
            message = f"{name}: {type(err).__name__}: {err}\n{traceback.format_exc(limit=4)}"
            args = _ErrorCreateArgs(C.sizeof(_ErrorCreateArgs), None, message.encode(), _INTERNAL)
            return frame.api.contents.error_create(C.byref(args))

    return handler


@functools.lru_cache(maxsize=None)
def available() -> bool:
    """True if the installed jaxlib's FFI header has the major version these structs copy."""
    try:
        with open(os.path.join(jax.ffi.include_dir(), "xla", "ffi", "api", "c_api.h")) as f:
            found = re.search(r"#define XLA_FFI_API_MAJOR (\d+)", f.read())
    except (OSError, AttributeError):
        return False
    return found is not None and int(found.group(1)) == API_VERSION[0]


def register(name: str, fn: Callable[[Sequence[np.ndarray], Sequence[np.ndarray]], None]) -> None:
    """Make `fn(args, rets)` the CPU handler of FFI target `name` (once a name per process; the same name
    again keeps the first function: a name must stand for one function, as cached programs refer to it)."""
    if name in _registered:
        return
    handler = _make_handler(name, fn)
    capsule_new = C.pythonapi.PyCapsule_New
    capsule_new.restype = C.py_object
    capsule_new.argtypes = (C.c_void_p, C.c_char_p, C.c_void_p)
    jax.ffi.register_ffi_target(name, capsule_new(C.cast(handler, C.c_void_p).value, None, None),
                                platform="cpu", api_version=1)
    _registered[name] = (fn, handler)


def call(name: str, results: Sequence[jax.ShapeDtypeStruct], *args: jax.Array) -> tuple[jax.Array, ...]:
    """Call the registered `name` from traced code; batched under `vmap` as one call with the whole batch."""
    out = jax.ffi.ffi_call(name, tuple(results), vmap_method="broadcast_all")(*args)
    return tuple(out)
