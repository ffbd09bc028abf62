"""`jaxphase bench sweep`: a sweep of P points x S seeds (`jaxphase.sweep`, one program) against one run of
P x S seeds of the same preset (`make_train` vmapped over seeds, the driver's chunk), in one process.

Both train the same batch of P x S independent runs; the sweep's differ in two hyperparameters
(ppo.learning_rate x ppo.ent_coef, around the preset's values), which it reads as traced values. Each
chunk is compiled apart (`lower().compile()`, timed), run once as a warm-up, then the two are timed
alternately, `chunks` times each (alternating, so that drift of the shared machine hits both); the figure
is the median env steps/s over all P x S runs (the sweep's target: at least 90% of the single run's).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from typing import Callable

import jax
import numpy as np


def _factor(points: int) -> tuple[int, int]:
    """points = a x b with a <= b and a as large as possible."""
    a = max(d for d in range(1, int(math.isqrt(points)) + 1) if points % d == 0)
    return a, points // a


def bench_grid(cfg, points: int) -> dict[str, list[float]]:
    """ppo.learning_rate (x 2^-1 .. 2^1 of the preset's) by ppo.ent_coef (x 0.5 .. 2), `points` in all."""
    a, b = _factor(points)
    lr = [float(f"{cfg.ppo.learning_rate * 2.0 ** x:.3g}") for x in np.linspace(-1, 1, a)] if a > 1 else [cfg.ppo.learning_rate]
    ent = [float(f"{max(cfg.ppo.ent_coef, 1e-3) * x:.3g}") for x in np.linspace(0.5, 2.0, b)] if b > 1 else [cfg.ppo.ent_coef]
    return {"ppo.learning_rate": lr, "ppo.ent_coef": ent}


def bench_sweep(config: str, points: int = 16, seeds: int = 4, chunks: int = 3, chunk_iterations: int = 1,
                progress: Callable | None = print) -> dict:
    from jaxphase.config import load_config
    from jaxphase.onpolicy.train import make_train
    from jaxphase.runs import seed_keys
    from jaxphase.sweep import compile_sweep, make_grid, make_sweep

    say = progress or (lambda *a: None)
    base = load_config(config, [f"run.chunk_iterations={chunk_iterations}"])
    grid = make_grid(base, bench_grid(base, points))
    total = points * seeds
    steps_per_chunk = chunk_iterations * base.steps_per_iteration * total

    # The single run: make_train once, total seeds, as the driver calls it.
    single_cfg = dataclasses.replace(base, run=dataclasses.replace(base.run, seeds=total))
    say(f"single run: {total} seeds of {config}; compiling")
    trainer = make_train(single_cfg)
    keys = jax.random.split(jax.random.PRNGKey(base.run.seed), total)
    state_1 = jax.jit(trainer.init_seeds)(keys)
    shared_1 = trainer.algorithm.shared
    t = time.perf_counter()
    chunk_1 = jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, None))).lower(state_1, shared_1).compile()
    compile_1 = time.perf_counter() - t

    say(f"sweep: {points} points x {seeds} seeds ({', '.join(f'{k}: {len(v)} values' for k, v in bench_grid(base, points).items())}); compiling")
    sweep = make_sweep(grid)
    values = jax.numpy.asarray(grid.values)
    keys_s = seed_keys(base.run.seed, seeds)
    t = time.perf_counter()
    init_s, chunk_s = compile_sweep(sweep, values, keys_s)
    compile_s = time.perf_counter() - t
    state_s = init_s(values, keys_s)

    def run_single(state):
        t0 = time.perf_counter()
        state, m = chunk_1(state, shared_1)
        jax.device_get(m)
        jax.block_until_ready(state)
        return state, time.perf_counter() - t0

    def run_sweep(state):
        t0 = time.perf_counter()
        state, m = chunk_s(values, state, sweep.shared)
        jax.device_get(m)
        jax.block_until_ready(state)
        return state, time.perf_counter() - t0

    state_1, warm_1 = run_single(state_1)
    state_s, warm_s = run_sweep(state_s)
    say(f"warm-up chunk: single {warm_1:.1f} s, sweep {warm_s:.1f} s; timing {chunks} chunks of each, alternating")
    t_1, t_s = [], []
    for i in range(chunks):
        state_1, a = run_single(state_1)
        state_s, b = run_sweep(state_s)
        t_1.append(a)
        t_s.append(b)
        say(f"  chunk {i + 1}: single {steps_per_chunk / a:,.0f} steps/s, sweep {steps_per_chunk / b:,.0f} steps/s")
    sps_1 = steps_per_chunk / statistics.median(t_1)
    sps_s = steps_per_chunk / statistics.median(t_s)
    return {
        "config": config, "method": base.method, "points": points, "seeds_per_point": seeds, "runs": total,
        "grid": bench_grid(base, points), "chunk_iterations": chunk_iterations,
        "env_steps_per_chunk": steps_per_chunk, "chunks": chunks,
        "single": {"sps_median": sps_1, "sps": [steps_per_chunk / x for x in t_1], "compile_s": compile_1},
        "sweep": {"sps_median": sps_s, "sps": [steps_per_chunk / x for x in t_s], "compile_s": compile_s},
        "ratio": sps_s / sps_1, "target": 0.9, "met": sps_s / sps_1 >= 0.9,
        "device": str(jax.devices()[0].platform), "jax": jax.__version__,
    }


def format_table(r: dict) -> str:
    from jaxphase.method_record import display

    rows = [("one run of {} seeds".format(r["runs"]), r["single"]),
            ("sweep {} points x {} seeds".format(r["points"], r["seeds_per_point"]), r["sweep"])]
    lines = [f"{r['config']} ({display(r['method'])}), {r['chunk_iterations']} iteration(s) per chunk, "
             f"{r['env_steps_per_chunk']:,} env steps per chunk, median of {r['chunks']} timed chunks",
             f"{'':<28} {'env steps/s':>12} {'compile s':>10}"]
    for name, x in rows:
        lines.append(f"{name:<28} {x['sps_median']:>12,.0f} {x['compile_s']:>10.1f}")
    lines.append(f"ratio sweep / single: {r['ratio']:.3f} (target >= {r['target']}: {'met' if r['met'] else 'missed'})")
    return "\n".join(lines)
