"""Several processes (hosts) training one run: `jax.distributed` started from the usual environment.

- By hand, on each host: `JAX_COORDINATOR_ADDRESS=host0:1234 JAX_NUM_PROCESSES=2 JAX_PROCESS_ID=<0|1>
  jaxphase train CONFIG ...` (the coordinator address is JAX's own variable; the other two are read here).
- Under SLURM (`srun`, one task per host): nothing to set, JAX detects the job's coordinator, count and id.

Every process runs the same program over one global device mesh (`jaxphase.sharding`); process 0 alone
writes the logs, checkpoints, plot and summary. On CPUs the cross-process collectives are gloo, JAX's
default there.
"""

from __future__ import annotations

import os

import jax

from jaxphase.config import ConfigError

_started = False


def _int_env(name: str) -> int | None:
    raw = os.environ.get(name)
    if raw is None or raw == "":
        return None
    if not raw.isdigit():
        raise ConfigError(f"{name}={raw!r}: allowed values are integers >= 0")
    return int(raw)


def requested() -> bool:
    """Whether the environment asks for more than one process."""
    count = _int_env("JAX_NUM_PROCESSES")
    if count is not None:
        return count > 1
    slurm = os.environ.get("SLURM_NTASKS") or os.environ.get("SLURM_NPROCS")
    return bool(os.environ.get("SLURM_JOB_ID")) and slurm is not None and slurm.isdigit() and int(slurm) > 1


def initialize() -> int:
    """Start `jax.distributed` once if the environment asks for several processes; the process count."""
    global _started
    if _started or not requested():
        return jax.process_count()
    count, pid = _int_env("JAX_NUM_PROCESSES"), _int_env("JAX_PROCESS_ID")
    if count is not None:  # by hand: all three variables
        address = os.environ.get("JAX_COORDINATOR_ADDRESS", "")
        if not address or pid is None:
            raise ConfigError("JAX_NUM_PROCESSES is set: also set JAX_COORDINATOR_ADDRESS=host:port and "
                              "JAX_PROCESS_ID (0 .. JAX_NUM_PROCESSES - 1) on every process")
        if pid >= count:
            raise ConfigError(f"JAX_PROCESS_ID={pid} is out of range: allowed 0 .. {count - 1}")
        jax.distributed.initialize(coordinator_address=address, num_processes=count, process_id=pid)
    else:  # SLURM: JAX reads the job's variables itself
        jax.distributed.initialize()
    _started = True
    return jax.process_count()


def is_primary() -> bool:
    """Process 0: the one that writes files."""
    return jax.process_index() == 0
