"""Startup against seed count, and throughput against device count, of the CPU temporal preset (issue 24).

    python benchmarks/scale_out.py startup [--seeds 4 64] [--init map vmap]
    python benchmarks/scale_out.py devices [--devices 1 2 4] [--seeds 64] [--batching vmap map]

Each measurement runs in a fresh process (no compile cache, its own forced host-device count) and prints
one JSON line; the parent prints the table and the ratios.

- `startup`: the driver's startup split into its parts: compile of `jit(init_seeds)`, its run, compile of the
  chunk `jit(vmap(chunk_shared))`, then the first and a second chunk's run (the second is steady state).
  `--init map` initialises the seeds by a sequential `lax.map` (the trainer's way until 2026-12-18), `vmap`
  by `jit(vmap(init))`.
- `devices`: env steps/s and seed-iterations/s of the driver's sharded chunk (`jaxphase.sharding`) on 1, 2, 4
  host devices of the same 2 cores, median over the steady chunks. `--batching vmap map` measures both
  `run.seed_batching` layouts (map: each seed alone in the one-seed program, bit for bit on any device count;
  its chunk compiles inside the first chunk, once per device) and prints map / vmap.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

PRESET = "configs/pyflags/temporal_cpu.yaml"
TIMEOUT_S = int(os.environ.get("SCALE_OUT_TIMEOUT_S", "900"))


def _child(args) -> dict:
    import jax

    from jaxphase.config import load_config
    from jaxphase.onpolicy.train import make_train
    from jaxphase.sharding import make_mesh

    overrides = [f"run.seeds={args.seeds}", f"run.chunk_iterations={args.chunk_iterations}",
                 f"run.devices={args.devices}"]
    cfg = load_config(args.config, overrides)
    trainer = make_train(cfg)
    keys = jax.random.split(jax.random.PRNGKey(0), cfg.run.seeds)
    mesh = make_mesh(cfg)
    init = trainer.init_seeds if args.init == "map" else jax.vmap(trainer.init)
    sharding = mesh.state_sharding(jax.eval_shape(init, keys))
    t = {}
    t0 = time.perf_counter()
    init_c = jax.jit(init, out_shardings=sharding).lower(keys).compile()
    t["init_compile_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    state = jax.block_until_ready(init_c(keys))
    t["init_run_s"] = time.perf_counter() - t0
    shared = trainer.algorithm.shared
    t0 = time.perf_counter()
    chunk = mesh.over_seeds(trainer.chunk_shared, sharding, args.batching)
    if args.batching == "vmap":
        chunk = chunk.lower(state, shared).compile()
    t["chunk_compile_s"] = time.perf_counter() - t0  # map: compiled in the first chunk (once per device)
    runs = []
    for _ in range(args.chunks):
        t0 = time.perf_counter()
        state, metrics = chunk(state, shared)
        jax.block_until_ready(metrics)
        runs.append(time.perf_counter() - t0)
    t["first_chunk_s"] = runs[0]
    steady = statistics.median(runs[1:]) if len(runs) > 1 else runs[0]
    t["steady_chunk_s"] = steady
    t["startup_s"] = t["init_compile_s"] + t["init_run_s"] + t["chunk_compile_s"]
    steps = cfg.steps_per_iteration * cfg.run.chunk_iterations * cfg.run.seeds
    t["sps"] = steps / steady
    t["seed_iterations_per_s"] = cfg.run.chunk_iterations * cfg.run.seeds / steady
    return {"seeds": args.seeds, "init": args.init, "batching": args.batching, "devices": mesh.devices,
            "mesh": list(mesh.shape),
            "chunk_iterations": cfg.run.chunk_iterations, **{k: round(v, 2) for k, v in t.items()}}


def _spawn(config: str, seeds: int, init: str, devices: int, chunk_iterations: int, chunks: int,
           batching: str = "vmap") -> dict:
    env = dict(os.environ)
    flags = [f for f in env.get("XLA_FLAGS", "").split() if not f.startswith("--xla_force_host_platform_device_count")]
    if devices > 1:
        flags.append(f"--xla_force_host_platform_device_count={devices}")
    env["XLA_FLAGS"] = " ".join(flags)
    cmd = [sys.executable, __file__, "_child", "--config", config, "--seeds", str(seeds), "--init", init,
           "--devices", str(devices), "--chunk-iterations", str(chunk_iterations), "--chunks", str(chunks),
           "--batching", batching]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        raise SystemExit(f"child timed out after {TIMEOUT_S} s: {' '.join(cmd)}") from None
    if done.returncode:
        raise SystemExit(f"child failed ({' '.join(cmd)}):\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["startup", "devices", "_child"])
    ap.add_argument("--config", default=PRESET)
    ap.add_argument("--seeds", type=int, nargs="+", default=None)
    ap.add_argument("--init", nargs="+", choices=["map", "vmap"], default=None)
    ap.add_argument("--devices", type=int, nargs="+", default=None)
    ap.add_argument("--batching", nargs="+", choices=["vmap", "map"], default=None)
    ap.add_argument("--chunk-iterations", type=int, default=2)
    ap.add_argument("--chunks", type=int, default=3)
    args = ap.parse_args()
    if args.mode == "_child":
        args.seeds, args.init, args.devices = args.seeds[0], args.init[0], args.devices[0]
        args.batching = (args.batching or ["vmap"])[0]
        print(json.dumps(_child(args)))
        return
    if args.mode == "startup":
        rows = [_spawn(args.config, s, i, 1, args.chunk_iterations, args.chunks)
                for i in (args.init or ["map", "vmap"]) for s in (args.seeds or [4, 64])]
        print(f"{'init':>5} {'seeds':>5} | init compile | init run | chunk compile | startup | first chunk | steady chunk")
        for r in rows:
            print(f"{r['init']:>5} {r['seeds']:>5} | {r['init_compile_s']:10.1f} s | {r['init_run_s']:6.1f} s | "
                  f"{r['chunk_compile_s']:11.1f} s | {r['startup_s']:5.1f} s | {r['first_chunk_s']:9.1f} s | "
                  f"{r['steady_chunk_s']:10.1f} s")
        for i in {r["init"] for r in rows}:
            mine = sorted((r for r in rows if r["init"] == i), key=lambda r: r["seeds"])
            if len(mine) > 1:
                print(f"{i}: startup {mine[-1]['seeds']} seeds / {mine[0]['seeds']} seeds = "
                      f"{mine[-1]['startup_s'] / mine[0]['startup_s']:.2f}x")
    else:
        seeds = (args.seeds or [64])[0]
        rows = [_spawn(args.config, seeds, (args.init or ["vmap"])[0], d, args.chunk_iterations, args.chunks, b)
                for b in (args.batching or ["vmap"]) for d in (args.devices or [1, 2, 4])]
        print(f"{'batching':>8} {'devices':>7} {'mesh':>7} | env steps/s | seed-iterations/s | ratio to 1 device | "
              f"startup | first chunk")
        for r in rows:
            base = next(x for x in rows if x["batching"] == r["batching"])
            print(f"{r['batching']:>8} {r['devices']:>7} {str(tuple(r['mesh'])):>7} | {r['sps']:11,.0f} | "
                  f"{r['seed_iterations_per_s']:17.2f} | {r['sps'] / base['sps']:17.2f} | {r['startup_s']:5.1f} s | "
                  f"{r['first_chunk_s']:9.1f} s")
        for r in rows:
            if r["batching"] == "map":
                v = next((x for x in rows if x["batching"] == "vmap" and x["devices"] == r["devices"]), None)
                if v is not None:
                    print(f"{r['devices']} device(s): map / vmap env steps/s = {r['sps'] / v['sps']:.2f}x")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
