"""What does XLA:CPU's `--xla_cpu_opt_preset=FAST_COMPILE` save the test suite, on top of its other fast-compile
flags (LLVM at -O0 without its expensive passes)?

Three workloads, each in a fresh process per flag set, the two flag sets alternating for `--rounds` rounds:
- `golden`: the 14 golden-metrics runs (tests/golden/write_metrics.py: every method on every env at smoke size,
  almost all compile time);
- `mjx`: one float64 MJX program, 20 env steps of Slide's physics in a `lax.scan` (the program of
  tests/test_mjx_step.py's float64 comparison);
- `mjx-batch`: the MJX batch child of the Fetch parity tests (tests/fetch_support.py `save_batch`: Slide's 8
  probes and 200 demonstrator episodes of 50 steps, float64 physics, over 2 CPU devices). That child compiles
  at full optimisation (it executes hundreds of episodes), so here the preset is compared with no flag at all,
  not on top of -O0.
Each process reports the seconds JAX spent tracing, lowering and in XLA's backend compile (jax.monitoring), and
its CPU and wall seconds; the table gives medians and the ratio of backend compile without / with the preset.
The golden workload also says whether each run still matches its committed fixture within the golden test's
tolerance.

    python benchmarks/pilots/fast_compile_preset.py [--rounds 2] [--workloads golden mjx mjx-batch]

Numbers: docs/benchmarks.md, "XLA:CPU's FAST_COMPILE preset in the suite (2026-12-25, fourth session)".
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BASE = "--xla_llvm_disable_expensive_passes=true --xla_backend_optimization_level=0"
PRESET = "--xla_cpu_opt_preset=FAST_COMPILE"
FLAGS = {"without": BASE, "with": f"{BASE} {PRESET}"}
FULL_OPT_FLAGS = {"without": "", "with": PRESET}  # mjx-batch: the child's own flags (none) against the preset


def _listen() -> dict:
    import jax.monitoring

    seconds: dict = {}

    def add(event: str, duration: float, **_) -> None:
        if event.startswith("/jax/core/compile/"):
            name = event.rsplit("/", 1)[-1].removesuffix("_duration")
            seconds[name] = seconds.get(name, 0.0) + duration

    jax.monitoring.register_event_duration_secs_listener(add)
    return seconds


def golden() -> dict:
    sys.path[:0] = [str(ROOT), str(ROOT / "tests"), str(ROOT / "tests" / "golden")]
    import tempfile

    import envs.fetch  # noqa: F401  (its XLA flag before JAX starts, as in the golden runs)
    seconds = _listen()
    import write_metrics as wm

    flags = os.environ["XLA_FLAGS"]
    from test_golden_metrics import _close  # imports tests/conftest.py, which adds the suite's flags: undone
    os.environ["XLA_FLAGS"] = flags

    differ = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in wm.RUNS:
            got = wm.train(name, Path(tmp)).splitlines()
            want = (wm.OUT / f"{name}.csv").read_text().splitlines()
            columns = want[0].split(",")
            if len(got) != len(want) or any(not _close(c, g, w) for grow, wrow in zip(got[1:], want[1:])
                                            for c, g, w in zip(columns, grow.split(","), wrow.split(","))):
                differ.append(name)
    return {"seconds": seconds, "runs_differing_from_fixture": differ}


def mjx() -> dict:
    sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
    import envs.fetch  # noqa: F401
    seconds = _listen()
    import fetch_support as fs

    fs.mjx_float64_probe("slide")  # tests/test_mjx_step.py's program: forward, then 20 env steps in a scan
    return {"seconds": seconds}


def mjx_batch() -> dict:
    sys.path[:0] = [str(ROOT), str(ROOT / "tests")]
    import envs.fetch  # noqa: F401
    seconds = _listen()
    import fetch_support as fs

    import tempfile

    with tempfile.TemporaryDirectory() as tmp:  # what the parity tests' child runs and writes
        fs.save_batch("slide", "mjx", 0, str(Path(tmp) / "batch.npz"))
    return {"seconds": seconds}


WORKLOADS = {"golden": golden, "mjx": mjx, "mjx-batch": mjx_batch}


def child(workload: str) -> None:
    start = time.perf_counter()
    out = WORKLOADS[workload]()
    usage = resource.getrusage(resource.RUSAGE_SELF)
    print(json.dumps({**out, "cpu_s": usage.ru_utime + usage.ru_stime, "wall_s": time.perf_counter() - start}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--workloads", nargs="+", choices=list(WORKLOADS), default=list(WORKLOADS))
    parser.add_argument("--child", choices=list(WORKLOADS), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        return child(args.child)
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAXPHASE_XLA_FLAGS", "JAXPHASE_CPU_DEVICES",
                                                            "JAX_COMPILATION_CACHE_DIR")}
    for workload in args.workloads:
        flag_sets = FULL_OPT_FLAGS if workload == "mjx-batch" else FLAGS
        extra = {"JAXPHASE_CPU_DEVICES": str(2)} if workload == "mjx-batch" else {}
        rows = {name: [] for name in flag_sets}
        for r in range(args.rounds):
            for name, flags in flag_sets.items():
                done = subprocess.run([sys.executable, __file__, "--child", workload], cwd=ROOT, text=True,
                                      capture_output=True, env={**env, **extra, "XLA_FLAGS": flags}, timeout=1200)
                if done.returncode:
                    sys.exit(f"{workload} {name} the preset: exit {done.returncode}\n{done.stderr[-3000:]}")
                row = json.loads(done.stdout.strip().splitlines()[-1])
                rows[name].append(row)
                s = row["seconds"]
                print(f"{workload} round {r + 1}, {name} the preset: trace {s.get('jaxpr_trace', 0):.1f} s, "
                      f"lower {s.get('jaxpr_to_mlir_module', 0):.1f} s, backend compile "
                      f"{s.get('backend_compile', 0):.1f} s, CPU {row['cpu_s']:.1f} s, wall {row['wall_s']:.1f} s"
                      + (f", runs differing from their fixture: {row['runs_differing_from_fixture']}"
                         if workload == "golden" else ""), flush=True)
        med = {name: {k: statistics.median(x["seconds"].get(k, 0.0) for x in rs)
                      for k in ("jaxpr_trace", "jaxpr_to_mlir_module", "backend_compile")}
               | {k: statistics.median(x[k] for x in rs) for k in ("cpu_s", "wall_s")} for name, rs in rows.items()}
        a, b = med["without"], med["with"]
        print(f"{workload}, medians of {args.rounds}: backend compile {a['backend_compile']:.1f} -> "
              f"{b['backend_compile']:.1f} s (x{a['backend_compile'] / b['backend_compile']:.2f} faster), CPU "
              f"{a['cpu_s']:.1f} -> {b['cpu_s']:.1f} s, wall {a['wall_s']:.1f} -> {b['wall_s']:.1f} s", flush=True)


if __name__ == "__main__":
    main()
