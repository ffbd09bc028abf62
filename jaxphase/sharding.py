"""The trainer on a device mesh: seeds (and, where a seed spans devices, its env batch) over `jax.devices()`.

The mesh has two axes, `seeds` and `envs`. Every leaf of the batched train state is split over `seeds` on
its leading axis; the env-batch leaves of a PPO-loop state (its `env_state` and `episodes`, whose second
axis is `ppo.num_envs`) are also split over `envs`. Everything else is left to XLA's sharding propagation
(GSPMD): where a seed spans devices, its loss is a mean over a batch split over `envs`, so the gradient
XLA computes is the average of the devices' partial gradients, reduced across them.

With only `seeds` split (envs axis of size 1) every device runs whole seeds. Vmapped (`run.seed_batching:
vmap`, the default) a device runs one batched program for the seeds it holds, which XLA:CPU compiles for that
count: the metrics equal one device's to float32 rounding, not bit for bit. With `seed_batching: map` each
device runs its own seeds one after the other, each in the same compiled one-seed program: bit for bit on
any device count (tests/test_scale_out.py). With `envs` split the batch reductions change order: equal
within float tolerance.

Several processes (`jaxphase.multihost`) see one global mesh of all their devices; `gather` brings a
sharded tree back to NumPy on every process, `put` places a host tree (e.g. a restored checkpoint, which is
always plain NumPy, so loadable on any device count) onto the mesh.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

from jaxphase import method_record
from jaxphase.config import ConfigError, TrainConfig

SEEDS, ENVS = "seeds", "envs"


@dataclasses.dataclass(frozen=True)
class TrainMesh:
    """The mesh a run trains on, and how its train state is laid out over it."""

    mesh: Mesh
    num_envs: int  # the env batch of one seed (PPO loop), 0 where env leaves are not split

    @property
    def devices(self) -> int:
        return self.mesh.size

    @property
    def shape(self) -> tuple[int, int]:
        return self.mesh.shape[SEEDS], self.mesh.shape[ENVS]

    @property
    def replicated(self) -> NamedSharding:
        return NamedSharding(self.mesh, P())

    @property
    def per_seed(self) -> NamedSharding:
        """Leading axis over `seeds` (metrics: (seeds, iterations, ...))."""
        return NamedSharding(self.mesh, P(SEEDS))

    def state_sharding(self, like: Any) -> Any:
        """A sharding per leaf of the batched train state `like` (arrays or `jax.eval_shape`'s shapes)."""
        split_envs = self.mesh.shape[ENVS] > 1

        def leaf(path, x) -> NamedSharding:
            shape = np.shape(x)
            if not shape:
                return self.replicated
            if split_envs and _is_env_leaf(path) and len(shape) >= 2 and shape[1] == self.num_envs:
                return NamedSharding(self.mesh, P(SEEDS, ENVS))
            return self.per_seed

        return jax.tree_util.tree_map_with_path(leaf, like)

    def over_seeds(self, chunk: Any, state_sharding: Any, seed_batching: str = "vmap") -> Any:
        """`chunk(state, shared) -> (state, metrics)` of one seed, over the batched state on this mesh: one
        program vmapped over the seeds ("vmap"), or each device's own seeds one at a time ("map", whole seeds
        per device; see `_one_seed_at_a_time`)."""
        if seed_batching == "vmap":
            return jax.jit(jax.vmap(chunk, in_axes=(0, None)), in_shardings=(state_sharding, self.replicated),
                           out_shardings=(state_sharding, self.per_seed))
        if self.mesh.shape[ENVS] > 1:
            raise ConfigError("run.seed_batching='map' runs whole seeds on each device: the layout splits "
                              "each seed's envs; use run.devices dividing run.seeds, or seed_batching 'vmap'")
        return self._one_seed_at_a_time(jax.jit(chunk))

    def _one_seed_at_a_time(self, one_seed: Any) -> Any:
        """Run the one-seed program `one_seed` on every seed, each on the device that holds it, and put the
        results back together as global arrays. Measured on XLA:CPU, both alternatives give float32-rounding
        gaps between device counts: `shard_map` (a program partitioned for several devices compiles
        differently from the one-device program) and `lax.map` over a device's seeds (1 and 4 devices differed
        from the first iteration; our reading: the loop's trip count, 4 seeds or 1, changes the compiled body).
        Here every seed runs the very same compiled program."""
        per_seed = self.per_seed
        placed: dict = {}  # device -> (shared, its copy there): reward phasing's demonstrations, copied once

        def run(state: Any, shared: Any) -> tuple[Any, Any]:
            leaves, treedef = jax.tree.flatten(state)
            shards = sorted(leaves[0].addressable_shards, key=lambda sh: sh.index[0].start or 0)
            states, metrics = [], []
            for shard in shards:  # dispatch is asynchronous: the devices run at once
                device = shard.device
                mine = [next(sh.data for sh in x.addressable_shards if sh.device == device) for x in leaves]
                if device not in placed or placed[device][0] is not shared:
                    placed[device] = (shared, jax.device_put(shared, device))
                shared_here = placed[device][1]
                # device_put: plain one-device arrays, as the stacked results of a chunk are (a shard keeps its
                # mesh in its type, and the one-seed program would compile twice)
                outs = [one_seed(jax.tree.unflatten(treedef, [jax.device_put(x[i], device) for x in mine]), shared_here)
                        for i in range(mine[0].shape[0])]
                states.append(jax.tree.map(lambda *xs: jnp.stack(xs), *[o[0] for o in outs]))
                metrics.append(jax.tree.map(lambda *xs: jnp.stack(xs), *[o[1] for o in outs]))
            seeds = leaves[0].shape[0]

            def assemble(sharding, *parts):
                return jax.make_array_from_single_device_arrays((seeds,) + parts[0].shape[1:], sharding, list(parts))

            return (jax.tree.map(lambda x, *parts: assemble(x.sharding, *parts), state, *states),
                    jax.tree.map(lambda *parts: assemble(per_seed, *parts), *metrics))

        return run

    def describe(self) -> str:
        s, e = self.shape
        kind = jax.devices()[0].platform
        hosts = f" on {jax.process_count()} processes" if jax.process_count() > 1 else ""
        return f"{self.devices} {kind} device(s){hosts}: seeds split {s} way(s), each seed's envs {e} way(s)"


def _is_env_leaf(path) -> bool:
    head = path[0] if path else None
    return getattr(head, "name", None) in ("env_state", "episodes")


def available_devices() -> int:
    return jax.device_count()


def resolve_devices(cfg: TrainConfig, available: int | None = None) -> tuple[int, int]:
    """(seed-axis, env-axis) sizes for `cfg.run.devices` (0: all devices, reduced to a count that fits).

    Seeds go over devices first (no communication); devices left over split each seed's env batch, which
    needs `ppo.num_envs` divisible by them. An explicit count that does not fit is a `ConfigError` naming
    the field and the counts that do."""
    available = jax.device_count() if available is None else available
    requested = cfg.run.devices
    seeds = cfg.run.seeds
    fetch = cfg.env.name.startswith("fetch-")
    offpolicy = method_record.is_off_policy(cfg.method)
    num_envs = 0 if offpolicy else cfg.ppo.num_envs
    whole_seeds = offpolicy or cfg.run.seed_batching == "map"  # a seed's envs stay on one device

    def layout(n: int) -> tuple[int, int] | None:
        s = math.gcd(seeds, n)
        e = n // s
        if e > 1 and (whole_seeds or num_envs % e):
            return None
        return s, e

    if requested == 0:
        if fetch:  # the MJX step splits its own batch over the local devices (envs.fetch.physics)
            return 1, 1
        for n in range(available, 0, -1):
            if layout(n) is not None:
                return layout(n)
    if requested > available:
        hint = (" (on a CPU, split it first: JAXPHASE_CPU_DEVICES=N or XLA_FLAGS=--xla_force_host_platform_device_count=N"
                " before JAX starts; `jaxphase train --devices N` does it for you)") if jax.devices()[0].platform == "cpu" else ""
        raise ConfigError(f"run.devices={requested} is out of range: this machine has {available} JAX device(s){hint}")
    if fetch and requested > 1:
        raise ConfigError(f"run.devices={requested}: {cfg.env.name}'s MJX step already splits its env batch over the "
                          f"local devices (JAXPHASE_CPU_DEVICES); allowed values for fetch envs: 0 or 1")
    found = layout(requested)
    if found is None:
        fits = [n for n in range(1, available + 1) if layout(n) is not None]
        why = ("an off-policy method splits only its seeds: run.devices must divide run.seeds" if offpolicy else
               "run.seed_batching='map' splits only the seeds: run.devices must divide run.seeds" if whole_seeds else
               f"the devices left after splitting {seeds} seed(s) must divide ppo.num_envs={num_envs}")
        raise ConfigError(f"run.devices={requested} does not fit: {why}; allowed values here: 0 (auto), "
                          f"{', '.join(map(str, fits))}")
    return found


def make_mesh(cfg: TrainConfig) -> TrainMesh:
    """The run's mesh over the first `run.devices` global devices (see `resolve_devices`)."""
    s, e = resolve_devices(cfg)
    devices = np.asarray(jax.devices()[: s * e]).reshape(s, e)
    offpolicy = method_record.is_off_policy(cfg.method)
    return TrainMesh(Mesh(devices, (SEEDS, ENVS)), 0 if offpolicy else cfg.ppo.num_envs)


def put(tree: Any, sharding: Any) -> Any:
    """Host or device arrays (the same on every process) onto the mesh; with several processes each fills
    its own shards. Leaves that are not arrays (Python numbers) pass through, as jit would take them."""
    if jax.process_count() == 1:
        return jax.device_put(tree, sharding)

    def one(x, s):
        if not isinstance(x, (np.ndarray, jax.Array)):
            return x
        x = np.asarray(x)
        return jax.make_array_from_callback(x.shape, s, lambda index: x[index])

    return jax.tree.map(one, tree, sharding)


def gather(tree: Any) -> Any:
    """A sharded tree as NumPy on every process (an all-gather across processes when there are several)."""
    if jax.process_count() == 1:
        return jax.device_get(tree)
    from jax.experimental import multihost_utils

    return multihost_utils.process_allgather(tree, tiled=True)
