"""`jaxphase bench startup` and `jaxphase bench devices`: the driver's startup against seed count, and its
throughput against device count, of a preset (default: the CPU temporal preset; issue 24).

Each measurement runs in a fresh process (`jaxphase.bench.child`: no compile cache, its own forced host-device
count); the parent collects one JSON object from each and prints the table and the ratios.

- startup: the driver's startup split into its parts: compile of `jit(init_seeds)`, its run, compile of the
  chunk `jit(vmap(chunk_shared))`, then the first and a second chunk's run (the second is steady state).
  `init="map"` initialises the seeds by a sequential `lax.map` (the trainer's way until 2026-12-18), `"vmap"`
  by `jit(vmap(init))`.
- devices: env steps/s and seed-iterations/s of the driver's sharded chunk (`jaxphase.sharding`) on 1, 2, 4
  host devices of the same cores, median over the steady chunks. `batching` "vmap" and "map" are the
  `run.seed_batching` layouts (map: each seed alone in the one-seed program, bit for bit on any device count;
  its chunk compiles inside the first chunk, once per device).
"""

from __future__ import annotations

import os
import statistics
import time
from typing import Callable, Sequence

from jaxphase.bench.child import child_main, run_child

PRESET = "configs/pyflags/temporal_cpu.yaml"
INITS = ("map", "vmap")
BATCHINGS = ("vmap", "map")


def measure(config: str, overrides: Sequence[str], seeds: int, init: str, devices: int, chunk_iterations: int,
            chunks: int, batching: str = "vmap") -> dict:
    """Startup parts and steady throughput of one driver chunk, in this process (JAX started with the devices)."""
    import jax

    from jaxphase.config import load_config
    from jaxphase.onpolicy.train import make_train
    from jaxphase.sharding import make_mesh

    cfg = load_config(config, [*overrides, f"run.seeds={seeds}", f"run.chunk_iterations={chunk_iterations}",
                               f"run.devices={devices}"])
    trainer = make_train(cfg)
    keys = jax.random.split(jax.random.PRNGKey(0), cfg.run.seeds)
    mesh = make_mesh(cfg)
    init_fn = trainer.init_seeds if init == "map" else jax.vmap(trainer.init)
    sharding = mesh.state_sharding(jax.eval_shape(init_fn, keys))
    t = {}
    t0 = time.perf_counter()
    init_c = jax.jit(init_fn, out_shardings=sharding).lower(keys).compile()
    t["init_compile_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    state = jax.block_until_ready(init_c(keys))
    t["init_run_s"] = time.perf_counter() - t0
    shared = trainer.algorithm.shared
    t0 = time.perf_counter()
    chunk = mesh.over_seeds(trainer.chunk_shared, sharding, batching)
    if batching == "vmap":
        chunk = chunk.lower(state, shared).compile()
    t["chunk_compile_s"] = time.perf_counter() - t0  # map: compiled in the first chunk (once per device)
    runs = []
    for _ in range(chunks):
        t0 = time.perf_counter()
        state, metrics = chunk(state, shared)
        jax.block_until_ready(metrics)
        runs.append(time.perf_counter() - t0)
    t["first_chunk_s"] = runs[0]
    steady = statistics.median(runs[1:]) if len(runs) > 1 else runs[0]
    t["steady_chunk_s"] = steady
    t["startup_s"] = t["init_compile_s"] + t["init_run_s"] + t["chunk_compile_s"]
    t["sps"] = cfg.steps_per_iteration * cfg.run.chunk_iterations * cfg.run.seeds / steady
    t["seed_iterations_per_s"] = cfg.run.chunk_iterations * cfg.run.seeds / steady
    return {"seeds": seeds, "init": init, "batching": batching, "devices": mesh.devices, "mesh": list(mesh.shape),
            "chunk_iterations": cfg.run.chunk_iterations, **{k: round(v, 2) for k, v in t.items()}}


def _xla_env(devices: int) -> dict[str, str]:
    """XLA_FLAGS for a child of `devices` host devices (a count already there is replaced)."""
    flags = [f for f in os.environ.get("XLA_FLAGS", "").split()
             if not f.startswith("--xla_force_host_platform_device_count")]
    if devices > 1:
        flags.append(f"--xla_force_host_platform_device_count={devices}")
    return {"XLA_FLAGS": " ".join(flags)}


def _spawn(config: str, overrides: Sequence[str], seeds: int, init: str, devices: int, chunk_iterations: int,
           chunks: int, batching: str, timeout_s: float) -> dict:
    kwargs = {"config": config, "overrides": list(overrides), "seeds": seeds, "init": init, "devices": devices,
              "chunk_iterations": chunk_iterations, "chunks": chunks, "batching": batching}
    return run_child("jaxphase.bench.scale_out", kwargs, _xla_env(devices), timeout_s)


def bench_startup(config: str = PRESET, overrides: Sequence[str] = (), seeds: Sequence[int] = (4, 64),
                  inits: Sequence[str] = INITS, chunk_iterations: int = 2, chunks: int = 3, timeout_s: float = 900,
                  progress: Callable[[str], None] | None = print) -> dict:
    """Startup parts per (init, seed count) on one device; returns the `--json` object."""
    say = progress or (lambda _msg: None)
    rows = []
    for init in inits:
        for s in seeds:
            rows.append(_spawn(config, overrides, s, init, 1, chunk_iterations, chunks, "vmap", timeout_s))
            say(f"  init {init}, {s} seeds: startup {rows[-1]['startup_s']:.1f} s")
    return {"config": config, "overrides": list(overrides), "rows": rows}


def bench_devices(config: str = PRESET, overrides: Sequence[str] = (), devices: Sequence[int] = (1, 2, 4),
                  seeds: int = 64, init: str = "vmap", batchings: Sequence[str] = ("vmap",), chunk_iterations: int = 2,
                  chunks: int = 3, timeout_s: float = 900, progress: Callable[[str], None] | None = print) -> dict:
    """Steady env steps/s per (batching, device count); returns the `--json` object."""
    say = progress or (lambda _msg: None)
    rows = []
    for b in batchings:
        for d in devices:
            rows.append(_spawn(config, overrides, seeds, init, d, chunk_iterations, chunks, b, timeout_s))
            say(f"  {b}, {d} device(s): {rows[-1]['sps']:,.0f} env steps/s")
    return {"config": config, "overrides": list(overrides), "rows": rows}


def format_startup(result: dict) -> str:
    rows = result["rows"]
    lines = [f"{result['config']}: startup against seeds (one device)",
             f"{'init':>5} {'seeds':>5} | init compile | init run | chunk compile | startup | first chunk | "
             "steady chunk"]
    for r in rows:
        lines.append(f"{r['init']:>5} {r['seeds']:>5} | {r['init_compile_s']:10.1f} s | {r['init_run_s']:6.1f} s | "
                     f"{r['chunk_compile_s']:11.1f} s | {r['startup_s']:5.1f} s | {r['first_chunk_s']:9.1f} s | "
                     f"{r['steady_chunk_s']:10.1f} s")
    for i in dict.fromkeys(r["init"] for r in rows):
        mine = sorted((r for r in rows if r["init"] == i), key=lambda r: r["seeds"])
        if len(mine) > 1:
            lines.append(f"{i}: startup {mine[-1]['seeds']} seeds / {mine[0]['seeds']} seeds = "
                         f"{mine[-1]['startup_s'] / mine[0]['startup_s']:.2f}x")
    return "\n".join(lines)


def format_devices(result: dict) -> str:
    rows = result["rows"]
    lines = [f"{result['config']}: throughput against devices",
             f"{'batching':>8} {'devices':>7} {'mesh':>7} | env steps/s | seed-iterations/s | ratio to the first | "
             "startup | first chunk"]
    for r in rows:
        base = next(x for x in rows if x["batching"] == r["batching"])
        lines.append(f"{r['batching']:>8} {r['devices']:>7} {str(tuple(r['mesh'])):>7} | {r['sps']:11,.0f} | "
                     f"{r['seed_iterations_per_s']:17.2f} | {r['sps'] / base['sps']:18.2f} | {r['startup_s']:5.1f} s | "
                     f"{r['first_chunk_s']:9.1f} s")
    for r in rows:
        if r["batching"] == "map":
            v = next((x for x in rows if x["batching"] == "vmap" and x["devices"] == r["devices"]), None)
            if v is not None:
                lines.append(f"{r['devices']} device(s): map / vmap env steps/s = {r['sps'] / v['sps']:.2f}x")
    return "\n".join(lines)


if __name__ == "__main__":
    child_main(measure)
