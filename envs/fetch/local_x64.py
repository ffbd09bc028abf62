"""Float64 arithmetic inside one part of a float32 JAX program (a local `jax.enable_x64`).

The MJX backend can step its physics in float64 while everything around it (env, networks, trainer) stays
float32 (`FetchConfig.mjx_precision`). Tracing under a local `jax.enable_x64(True)` gives float64 operations,
but JAX lowers some primitives by tracing a helper at lowering time, outside that context, where the
helper's float64 constants are silently made float32 (jax-ml/jax#5982). For the MJX step the primitives hit
are `argmin` and `argmax` (the collision routines): lowering fails with "reduce operand dtypes should match
corresponding initial value dtypes". `allow_local_x64()` re-registers their lowering so that a 64-bit
operand is lowered with x64 enabled; 32-bit operands and programs run with x64 on globally are lowered
exactly as before (the wrapped rule is JAX's own).
"""

from __future__ import annotations

import contextlib

import jax
import numpy as np
from jax import lax
from jax.interpreters import mlir

_installed = False


def _wide(avals) -> bool:
    return any(np.dtype(a.dtype).itemsize == 8 for a in avals if hasattr(a, "dtype"))


def allow_local_x64() -> None:
    """Make argmin / argmax of 64-bit operands lower correctly when x64 is off globally (idempotent)."""
    global _installed
    if _installed:
        return
    from jax._src.interpreters import mlir as mlir_internal  # the registered rule; jax is pinned < 0.11

    for primitive in (lax.argmin_p, lax.argmax_p):
        entry = mlir_internal._lowerings[primitive]

        def lowering(ctx, *args, _rule=entry.rule, **params):
            wide = _wide(ctx.avals_in) and not jax.config.jax_enable_x64
            with jax.enable_x64(True) if wide else contextlib.nullcontext():
                return _rule(ctx, *args, **params)

        mlir.register_lowering(primitive, lowering, inline=entry.inline)
    _installed = True
