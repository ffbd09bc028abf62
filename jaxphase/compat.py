"""Compatibility shims for third-party code run beside ours (benchmarks and API checks only).

brax 0.14.2's PPO trainer calls `jax.device_put_replicated`, which jax 0.10 removed (it raises
AttributeError). The shim below restores its single-host meaning: stack the value once per device and
put it on the first device, which is what pmap over one CPU device needs.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def install_brax_shims() -> None:
    try:
        jax.device_put_replicated  # noqa: B018
        return
    except AttributeError:
        pass

    def device_put_replicated(x, devices):
        return jax.tree.map(lambda a: jax.device_put(jnp.stack([jnp.asarray(a)] * len(devices)), devices[0]), x)

    jax.device_put_replicated = device_put_replicated
