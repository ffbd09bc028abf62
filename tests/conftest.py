"""Suite-wide setup that must happen before any test imports JAX.

Compile time is most of this suite's time on 2 cores (smoke-size programs run for milliseconds and compile for
seconds), so tests compile with XLA's cheapest backend passes: LLVM at -O0 and no expensive passes. That halves
the compile CPU time of a compile-bound test (224 s -> 123 s user time on the curriculum-rows test) and costs
execution time (+22% on the PPO learning test). It changes how fast the compiled code runs, not what it
computes. Child processes inherit it; the golden-metrics runs (tests/golden) and the execution-heavy MJX batch
child (fetch_support) drop it and compile as users do. `JAXPHASE_TEST_FULL_OPT=1` turns it off.
"""

from __future__ import annotations

import os

FAST_COMPILE_FLAGS = ("--xla_backend_optimization_level=0", "--xla_llvm_disable_expensive_passes=true")

if os.environ.get("JAXPHASE_TEST_FULL_OPT") != "1":
    _flags = os.environ.get("XLA_FLAGS", "").split()
    os.environ["XLA_FLAGS"] = " ".join(_flags + [f for f in FAST_COMPILE_FLAGS if f not in _flags])
