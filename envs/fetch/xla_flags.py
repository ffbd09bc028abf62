"""The XLA:CPU flag MJX needs, set before JAX creates its CPU client.

`--xla_cpu_use_fusion_emitters=false`: without it a vmapped MJX step at batch 64 took 40 s on this CPU
(kinematics' scatter/gather), with it 10 ms per substep (../shared/spec/fetch.md). XLA reads XLA_FLAGS
once per process, when the first computation creates the client, so importing `envs.fetch` adds the
flag to XLA_FLAGS if no computation has run yet. It then applies to every JAX program in the process
(its effect on the PyFlags and PPO programs is measured in docs/benchmarks.md).

Override: set `JAXPHASE_XLA_FLAGS=keep` to leave the fusion flag out, or put your own
`--xla_cpu_use_fusion_emitters=...` in XLA_FLAGS (an explicit value is never changed).

Host devices: XLA:CPU runs one MJX program on about one core (measured: 1.2 of 2 cores busy). With
`JAXPHASE_CPU_DEVICES=N` (or `request_cpu_devices(N)` before JAX starts) the CPU is split into N JAX
devices (`--xla_force_host_platform_device_count=N`), and `MjxPhysics` shards its batch over them, one
device per core. Off by default: it changes `jax.devices()` for the whole process (Brax's trainers pmap
over all local devices). An explicit request is honoured even with `JAXPHASE_XLA_FLAGS=keep`; a device
count already in XLA_FLAGS wins, and a request that comes too late (JAX started) warns.
"""

from __future__ import annotations

import os
import warnings

FLAG = "--xla_cpu_use_fusion_emitters"
VALUE = f"{FLAG}=false"
DEVICES_FLAG = "--xla_force_host_platform_device_count"


def _client_started() -> bool:
    try:
        from jax._src import xla_bridge

        return bool(getattr(xla_bridge, "_backends", {}))
    except Exception:  # noqa: BLE001 - private API; assume the worst
        return True


def request_cpu_devices(n: int, field: str = "cpu devices") -> bool:
    """Split the CPU into `n` JAX devices if no JAX computation has run yet and XLA_FLAGS does not set a
    device count already; True when `n` host devices are (or will be) in effect. `field` names the
    setting in the error message."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"{field}={n!r}: allowed values are integers >= 1")
    flags = os.environ.get("XLA_FLAGS", "")
    if DEVICES_FLAG in flags:
        return f"{DEVICES_FLAG}={n}" in flags.split()
    if "jax" in __import__("sys").modules and _client_started():
        return False
    if n > 1:
        os.environ["XLA_FLAGS"] = f"{flags} {DEVICES_FLAG}={n}".strip()
    return True


def apply() -> bool:
    """Add the flag to XLA_FLAGS if allowed and still in time; True when it is (or will be) in effect.
    Also honours `JAXPHASE_CPU_DEVICES=N` (see `request_cpu_devices`)."""
    devices = os.environ.get("JAXPHASE_CPU_DEVICES", "")
    if devices:
        if not devices.isdigit() or int(devices) < 1:
            raise ValueError(f"JAXPHASE_CPU_DEVICES={devices!r}: allowed values are integers >= 1")
        if not request_cpu_devices(int(devices), "JAXPHASE_CPU_DEVICES"):
            warnings.warn(f"JAXPHASE_CPU_DEVICES={devices} not applied: XLA_FLAGS sets another "
                          f"{DEVICES_FLAG}, or JAX started before envs.fetch was imported", stacklevel=2)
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
