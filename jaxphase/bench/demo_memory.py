"""Memory of reward phasing's demonstrations per seed: shared (one unbatched argument) against a copy per seed.

    python benchmarks/demo_memory.py [--config configs/fetch-pick-and-place/reward_authors_cpu.yaml]
                                     [--seeds 1 2 4]

For each seed count, compiles (does not run) the driver's chunk `jit(vmap(chunk_shared, in_axes=(0, None)))`
and the alternative that gives every seed its own copy (`in_axes=(0, 0)` on demonstrations broadcast to the
seeds, as the train state held them before), and prints XLA's memory analysis of both (arguments, temporaries)
with the ratio, the demonstrations' size, and the train state's size per seed (what a checkpoint stores).
The demonstrations are collected once into a temporary file (reward.demo_episodes episodes).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

from jaxphase.config import load_config
from jaxphase.envs_registry import make_env
from jaxphase.onpolicy.train import make_train
from jaxphase.reward.demonstrations import collect, save

MB = 1024 * 1024


def nbytes(tree) -> int:
    return int(sum(np.prod(x.shape) * np.dtype(x.dtype).itemsize for x in jax.tree.leaves(tree)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="configs/fetch-pick-and-place/reward_authors_cpu.yaml")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 4])
    args = ap.parse_args()
    cfg = load_config(args.config)
    env, spec = make_env(cfg.env)
    t0 = time.perf_counter()
    demos = collect(env, spec, cfg.env.name, cfg.reward.demo_episodes, env.horizon, jax.random.PRNGKey(0))
    print(f"{cfg.reward.demo_episodes} demonstration episodes, {demos.size:,} transitions, collected in "
          f"{time.perf_counter() - t0:.0f} s")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = save(demos, Path(tmp) / "demos.npz")
        for seeds in args.seeds:
            c = load_config(args.config, [f"run.seeds={seeds}", f"reward.demo_file={path}"])
            trainer = make_train(c)
            shared = trainer.algorithm.shared
            state = jax.eval_shape(trainer.init_seeds, jax.random.split(jax.random.PRNGKey(0), seeds))
            copies = jax.tree.map(lambda x: jax.ShapeDtypeStruct((seeds,) + x.shape, x.dtype), shared)
            ours = jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, None))).lower(state, shared).compile()
            alt = jax.jit(jax.vmap(trainer.chunk_shared, in_axes=(0, 0))).lower(state, copies).compile()
            a, b = ours.memory_analysis(), alt.memory_analysis()
            row = {"seeds": seeds, "demos_mb": nbytes(shared) / MB, "state_per_seed_mb": nbytes(state) / seeds / MB,
                   "shared_args_mb": a.argument_size_in_bytes / MB, "shared_temp_mb": a.temp_size_in_bytes / MB,
                   "per_seed_args_mb": b.argument_size_in_bytes / MB, "per_seed_temp_mb": b.temp_size_in_bytes / MB}
            row["ratio_args"] = row["per_seed_args_mb"] / row["shared_args_mb"]
            rows.append(row)
            print(json.dumps({k: round(v, 2) if isinstance(v, float) else v for k, v in row.items()}), flush=True)
    print(f"\n{'seeds':>5} {'demos MB':>9} {'state/seed MB':>14} {'args shared':>12} {'args per-seed copy':>19} "
          f"{'ratio':>6} {'temp shared':>12} {'temp copy':>10}")
    for r in rows:
        print(f"{r['seeds']:>5} {r['demos_mb']:>9.1f} {r['state_per_seed_mb']:>14.2f} {r['shared_args_mb']:>12.1f} "
              f"{r['per_seed_args_mb']:>19.1f} {r['ratio_args']:>6.2f} {r['shared_temp_mb']:>12.1f} "
              f"{r['per_seed_temp_mb']:>10.1f}")


if __name__ == "__main__":
    main()
