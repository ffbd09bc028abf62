"""`jaxphase bench demo-memory`: the memory of reward phasing's demonstrations per seed count, shared (one
unbatched argument, as the driver runs) against a copy per seed.

For each seed count, compiles (does not run) the driver's chunk `jit(vmap(chunk_shared, in_axes=(0, None)))`
and the alternative that gives every seed its own copy (`in_axes=(0, 0)` on demonstrations broadcast to the
seeds, as the train state held them before 2026-12-17), and reports XLA's memory analysis of both (arguments,
temporaries) with the ratio, the demonstrations' size, and the train state's size per seed (what a checkpoint
stores). The demonstrations are collected once into a temporary file (`reward.demo_episodes` episodes of the
clean rule player).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

PRESET = "configs/fetch-pick-and-place/reward_authors_cpu.yaml"
MB = 1024 * 1024


def nbytes(tree) -> int:
    """Bytes of a pytree of arrays or shape-dtype structs."""
    import jax
    import numpy as np

    return int(sum(np.prod(x.shape) * np.dtype(x.dtype).itemsize for x in jax.tree.leaves(tree)))


def bench_demo_memory(config: str = PRESET, overrides: Sequence[str] = (), seeds: Sequence[int] = (1, 2, 4),
                      progress: Callable[[str], None] | None = print) -> dict:
    """One row per seed count; returns the `--json` object. `config` must be a reward-phasing preset
    (`jaxphase.config.ConfigError` otherwise)."""
    import jax

    from jaxphase.config import ConfigError, load_config
    from jaxphase.envs_registry import make_env
    from jaxphase.onpolicy.train import make_train
    from jaxphase.reward.demonstrations import collect, save

    say = progress or (lambda _msg: None)
    cfg = load_config(config, list(overrides))
    if cfg.method != "reward":
        raise ConfigError(f"{config}: method={cfg.method}; demo-memory measures a reward-phasing preset "
                          "(method: reward)")
    env, spec = make_env(cfg.env)
    t0 = time.perf_counter()
    demos = collect(env, spec, cfg.env.name, cfg.reward.demo_episodes, env.horizon, jax.random.PRNGKey(0))
    say(f"  {cfg.reward.demo_episodes} demonstration episodes, {demos.size:,} transitions, collected in "
        f"{time.perf_counter() - t0:.0f} s")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = save(demos, Path(tmp) / "demos.npz")
        for n in seeds:
            trainer = make_train(load_config(config, [*overrides, f"run.seeds={n}", f"reward.demo_file={path}"]))
            shared = trainer.algorithm.shared
            state = jax.eval_shape(trainer.init_seeds, jax.random.split(jax.random.PRNGKey(0), n))
            copies = jax.tree.map(lambda x: jax.ShapeDtypeStruct((n,) + x.shape, x.dtype), shared)
            ours = jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, None))).lower(state, shared).compile()
            alt = jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, 0))).lower(state, copies).compile()
            a, b = ours.memory_analysis(), alt.memory_analysis()
            row = {"seeds": n, "demos_mb": nbytes(shared) / MB, "state_per_seed_mb": nbytes(state) / n / MB,
                   "shared_args_mb": a.argument_size_in_bytes / MB, "shared_temp_mb": a.temp_size_in_bytes / MB,
                   "per_seed_args_mb": b.argument_size_in_bytes / MB, "per_seed_temp_mb": b.temp_size_in_bytes / MB}
            row["ratio_args"] = row["per_seed_args_mb"] / row["shared_args_mb"]
            rows.append(row)
            say(f"  {n} seed(s): arguments {row['shared_args_mb']:.1f} MB shared, {row['per_seed_args_mb']:.1f} MB "
                "with a copy per seed")
    return {"config": config, "overrides": list(overrides), "demo_episodes": cfg.reward.demo_episodes,
            "transitions": int(demos.size), "rows": rows}


def format_table(result: dict) -> str:
    lines = [f"{result['config']}: {result['demo_episodes']} demonstration episodes ({result['transitions']:,} "
             "transitions), XLA's memory analysis of the driver's chunk",
             f"{'seeds':>5} {'demos MB':>9} {'state/seed MB':>14} {'args shared':>12} {'args per-seed copy':>19} "
             f"{'ratio':>6} {'temp shared':>12} {'temp copy':>10}"]
    for r in result["rows"]:
        lines.append(f"{r['seeds']:>5} {r['demos_mb']:>9.1f} {r['state_per_seed_mb']:>14.2f} "
                     f"{r['shared_args_mb']:>12.1f} {r['per_seed_args_mb']:>19.1f} {r['ratio_args']:>6.2f} "
                     f"{r['shared_temp_mb']:>12.1f} {r['per_seed_temp_mb']:>10.1f}")
    return "\n".join(lines)
