"""The XLA:CPU flag MJX needs, set before JAX creates its CPU client.

`--xla_cpu_use_fusion_emitters=false`: without it a vmapped MJX step at batch 64 took 40 s on this CPU
(kinematics' scatter/gather), with it 10 ms per substep (../shared/spec/fetch.md). XLA reads XLA_FLAGS
once per process, when the first computation creates the client, so importing `envs.fetch` adds the
flag to XLA_FLAGS if no computation has run yet. It then applies to every JAX program in the process
(its effect on the PyFlags and PPO programs is measured in docs/benchmarks.md).

Override: set `JAXPHASE_XLA_FLAGS=keep` to leave XLA_FLAGS untouched, or put your own
`--xla_cpu_use_fusion_emitters=...` in XLA_FLAGS (an explicit value is never changed).
"""

from __future__ import annotations

import os
import warnings

FLAG = "--xla_cpu_use_fusion_emitters"
VALUE = f"{FLAG}=false"


def _client_started() -> bool:
    try:
        from jax._src import xla_bridge

        return bool(getattr(xla_bridge, "_backends", {}))
    except Exception:  # noqa: BLE001 - private API; assume the worst
        return True


def apply() -> bool:
    """Add the flag to XLA_FLAGS if allowed and still in time; True when it is (or will be) in effect."""
    flags = os.environ.get("XLA_FLAGS", "")
    if FLAG in flags:
        return VALUE in flags
    if os.environ.get("JAXPHASE_XLA_FLAGS", "") == "keep":
        return False
    if "jax" in __import__("sys").modules and _client_started():
        return False
    os.environ["XLA_FLAGS"] = f"{flags} {VALUE}".strip()
    return True


def in_effect() -> bool:
    return VALUE in os.environ.get("XLA_FLAGS", "")


def warn_if_missing() -> None:
    """Warn when MJX will run on XLA:CPU without the flag (its programs then compile and run far slower)."""
    import jax

    if jax.default_backend() == "cpu" and not in_effect():
        warnings.warn(
            f"MJX on XLA:CPU without XLA_FLAGS={VALUE}: import envs.fetch before running any JAX computation "
            "(or set the flag yourself); without it the MJX step is about 100x slower.", stacklevel=3)
