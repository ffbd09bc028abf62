"""What two changes to how the MJX env step is traced save (2026-12-16): side by side in one run.

- `twice`, the step as before: `envs.fetch.physics.chunked_vmap` hands a vmapped env's batch to MJX through
  `jax.custom_batching.custom_vmap`, which traces the function for one env even where only the batch rule
  runs, and the batch rule traced MJX's step a second time (`MjxPhysics(..., trace_once=False)`); and a
  Slide step (blocked fingers) ran MJX's kinematics again after its substeps, a second copy of it in the
  program (`MjxPhysics(..., share_kinematics=False)`).
- `once`: that one trace's jaxpr is also what the batch rule vmaps (shipped), kinematics still copied.
- `shipped`: also the substep loop runs n + 1 times, each starting with the kinematics, the last stopping
  there (one copy of the kinematics).

Each variant in a fresh process (MJX on 2 CPU devices): the bench's rollout (`jaxphase bench env`:
`lax.scan` of `--steps` vmapped env steps from `--batch` resets) lowered (tracing) and compiled (XLA)
apart, then the median of 3 timed runs and a checksum of the observations. Variants alternate for
`--repeats` rounds; medians and ratios printed. MJX's physics in float32 (`precision="float32"`), as these
figures were taken: in float64, the CPU default since 2026-12-16, `trace_once` does not apply (the step is
one opaque primitive, `envs.fetch.local_x64`).

    python benchmarks/mjx_step_program.py [--task slide] [--batch 64] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


VARIANTS = {"twice": (False, False), "once": (True, False), "shipped": (True, True)}


def measure(task: str, batch: int, steps: int, variant: str) -> dict:
    os.environ["JAXPHASE_CPU_DEVICES"] = "2"
    sys.path.insert(0, REPO)
    import envs.fetch  # noqa: F401  (XLA flags before JAX starts)
    import jax

    from envs.fetch.config import FetchConfig
    from envs.fetch.env import Fetch
    from envs.fetch.physics import MjxPhysics
    from jaxphase.bench.fetch import _rollout

    env = Fetch(FetchConfig(task=task, backend="mjx", horizon=10**9))
    trace_once, share_kinematics = VARIANTS[variant]
    p = env.physics
    env.physics = MjxPhysics(p.model, p.n_substeps, p.block_gripper, p.chunk, devices=p.devices, precision="float32",
                             trace_once=trace_once, share_kinematics=share_kinematics)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    fn = _rollout(env, batch, steps)
    t0 = time.perf_counter()
    lowered = fn.lower(state)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    t2 = time.perf_counter()
    compiled(state).block_until_ready()
    runs = []
    for _ in range(3):
        t = time.perf_counter()
        checksum = compiled(state).block_until_ready()
        runs.append(time.perf_counter() - t)
    return {"trace_s": t1 - t0, "compile_s": t2 - t1, "steps_per_s": batch * steps / statistics.median(runs),
            "checksum": float(checksum)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="slide", choices=("slide", "pick-and-place"))
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--_one", choices=tuple(VARIANTS), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args._one:
        print(json.dumps(measure(args.task, args.batch, args.steps, args._one)))
        return
    rows = {v: [] for v in VARIANTS}
    for r in range(args.repeats):
        for variant in VARIANTS:
            proc = subprocess.run([sys.executable, __file__, "--task", args.task, "--batch", str(args.batch),
                                   "--steps", str(args.steps), "--_one", variant], cwd=REPO,
                                  capture_output=True, text=True)
            if proc.returncode:
                sys.exit(f"the {variant} run failed:\n{proc.stderr[-3000:]}")
            row = json.loads(proc.stdout.strip().splitlines()[-1])
            rows[variant].append(row)
            print(f"round {r + 1}, traced {variant}: trace {row['trace_s']:.1f} s, compile {row['compile_s']:.1f} s, "
                  f"{row['steps_per_s']:.0f} steps/s, checksum {row['checksum']:.6f}", flush=True)
    med = {v: {k: statistics.median(x[k] for x in rs) for k in ("trace_s", "compile_s", "steps_per_s")}
           for v, rs in rows.items()}
    print(f"{args.task}, batch {args.batch}, MJX on 2 devices, medians of {args.repeats}:")
    print(f"{'variant':>16} {'trace s':>8} {'compile s':>10} {'total s':>8} {'steps/s':>8}")
    for v, m in med.items():
        print(f"{v:>16} {m['trace_s']:>8.1f} {m['compile_s']:>10.1f} {m['trace_s'] + m['compile_s']:>8.1f} "
              f"{m['steps_per_s']:>8.0f}")
    total = {v: med[v]["trace_s"] + med[v]["compile_s"] for v in med}
    for v in ("once", "shipped"):
        print(f"{v} against twice: tracing x{med['twice']['trace_s'] / med[v]['trace_s']:.2f} faster, trace + compile "
              f"{total['twice']:.1f} -> {total[v]:.1f} s (x{total['twice'] / total[v]:.2f}), steps/s "
              f"x{med[v]['steps_per_s'] / med['twice']['steps_per_s']:.2f}")


if __name__ == "__main__":
    main()
