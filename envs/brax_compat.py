"""Lets Brax's own trainers (`brax.training.agents.ppo/sac.train`) run on this project's envs, unchanged.

brax 0.14.2 (the newest release) calls `jax.device_put_replicated`, which jax 0.10 removed: its PPO and SAC
stop with an AttributeError before the first step, on any env. `install()` restores the function with its
documented single-host meaning (the value stacked once per device, each slice on its device), and does
nothing where jax still has it. `import envs` calls it, so a user who builds one of our envs can call Brax's
trainers the way Brax's docs show.
"""

from __future__ import annotations

import jax
import numpy as np


def _device_put_replicated(x, devices):
    """`jax.device_put_replicated(x, devices)`: x stacked along a new leading axis, slice i on devices[i]."""
    devices = list(devices)
    if not devices:
        raise ValueError("device_put_replicated: `devices` must be a non-empty sequence of devices")
    def put(a):
        stacked = np.stack([np.asarray(a)] * len(devices))
        if len(devices) == 1:
            return jax.device_put(stacked, devices[0])
        mesh = jax.sharding.Mesh(np.array(devices), ("replica",))
        spec = jax.sharding.PartitionSpec("replica")
        return jax.device_put(stacked, jax.sharding.NamedSharding(mesh, spec))

    return jax.tree.map(put, x)


def install() -> bool:
    """Adds `jax.device_put_replicated` where it is missing; True if it installed the shim."""
    if hasattr(jax, "device_put_replicated"):
        return False
    jax.device_put_replicated = _device_put_replicated
    return True
