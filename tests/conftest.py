"""Suite-wide setup that must happen before any test imports JAX.

Compile time is most of this suite's time on 2 cores (smoke-size programs run for milliseconds and compile for
seconds), so tests compile without LLVM's expensive passes: 224 s -> 186 s of CPU on the compile-bound
curriculum-rows test (tests/test_reproduce.py). LLVM at -O0 as well would halve it (123 s), but it changes
float32 rounding: two bit-for-bit tests (test_pyflags_actions' unit actions, test_fetch_env's MJX precision)
failed under it, measured on a clean clone, so it is not used. Child processes inherit the flag; the
golden-metrics runs (tests/golden) and the execution-heavy MJX batch child (fetch_support) drop it and compile
as users do. `JAXPHASE_TEST_FULL_OPT=1` turns it off.
"""

from __future__ import annotations

import os

FAST_COMPILE_FLAGS = ("--xla_llvm_disable_expensive_passes=true",)

if os.environ.get("JAXPHASE_TEST_FULL_OPT") != "1":
    _flags = os.environ.get("XLA_FLAGS", "").split()
    os.environ["XLA_FLAGS"] = " ".join(_flags + [f for f in FAST_COMPILE_FLAGS if f not in _flags])
