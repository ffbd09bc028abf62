"""`jaxphase bench mjx-trace`: tracing, compile and run time of the Fetch MJX step program, the shipped one
against the two ways it was traced before 2026-12-16, side by side in one run.

- `twice`, the step as before: `envs.fetch.physics.chunked_vmap` hands a vmapped env's batch to MJX through
  `jax.custom_batching.custom_vmap`, which traces the function for one env even where only the batch rule
  runs, and the batch rule traced MJX's step a second time (`MjxPhysics(..., trace_once=False)`); and a
  Slide step (blocked fingers) ran MJX's kinematics again after its substeps, a second copy of it in the
  program (`MjxPhysics(..., share_kinematics=False)`).
- `once`: that one trace's jaxpr is also what the batch rule vmaps (shipped), kinematics still copied.
- `shipped`: also the substep loop runs n + 1 times, each starting with the kinematics, the last stopping
  there (one copy of the kinematics).

Each variant in a fresh process (`jaxphase.bench.child`; MJX on `cpu_devices` CPU devices): the workload of
`jaxphase bench env fetch-*` (`jaxphase.bench.fetch.jax_rollout`: `lax.scan` of `scan_steps` vmapped env steps
from `batch` resets) lowered (tracing) and compiled (XLA) apart, then the median of 3 timed runs and a
checksum of the observations. Variants alternate for `repeats` rounds; medians and ratios. MJX's physics in
float32 by default; `precision="float64"` (the CPU default since 2026-12-16: the step is one opaque primitive,
`envs.fetch.local_x64`) compares the same variants there, where `twice` traces MJX's step for the primitive's
output types and again when it is lowered, and `once` lowers the batch of that first trace's jaxpr (shipped
since 2026-12-25).
"""

from __future__ import annotations

import statistics
import time
from typing import Callable

from jaxphase.bench.child import child_main, run_child

VARIANTS = {"twice": (False, False), "once": (True, False), "shipped": (True, True)}  # trace_once, share_kinematics
TASKS = ("slide", "pick-and-place")


def measure(task: str, batch: int, scan_steps: int, variant: str, precision: str = "float32") -> dict:
    """Trace, compile and run time of one variant's rollout, in this process (JAXPHASE_CPU_DEVICES set)."""
    import envs.fetch  # noqa: F401  (XLA flags before JAX starts)
    import jax

    from envs.fetch.config import FetchConfig
    from envs.fetch.env import Fetch
    from envs.fetch.physics import MjxPhysics
    from jaxphase.bench.fetch import jax_rollout

    env = Fetch(FetchConfig(task=task, backend="mjx", horizon=10**9))
    trace_once, share_kinematics = VARIANTS[variant]
    p = env.physics
    env.physics = MjxPhysics(p.model, p.n_substeps, p.block_gripper, p.chunk, devices=p.devices, precision=precision,
                             trace_once=trace_once, share_kinematics=share_kinematics)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    fn = jax_rollout(env, batch, scan_steps)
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
    return {"variant": variant, "trace_s": t1 - t0, "compile_s": t2 - t1,
            "steps_per_s": batch * scan_steps / statistics.median(runs), "checksum": float(checksum),
            "devices": jax.local_device_count()}


def bench_mjx_trace(task: str = "slide", batch: int = 64, scan_steps: int = 10, repeats: int = 2,
                    cpu_devices: int = 2, timeout_s: float = 900,
                    progress: Callable[[str], None] | None = print, precision: str = "float32") -> dict:
    """Every variant, alternating, `repeats` rounds; returns the `--json` object (per-round rows and medians)."""
    say = progress or (lambda _msg: None)
    rows = []
    for r in range(repeats):
        for variant in VARIANTS:
            row = run_child("jaxphase.bench.mjx_trace", {"task": task, "batch": batch, "scan_steps": scan_steps,
                                                         "variant": variant, "precision": precision},
                            {"JAXPHASE_CPU_DEVICES": str(cpu_devices)}, timeout_s)
            rows.append({"round": r + 1, **row})
            say(f"  round {r + 1}, traced {variant}: trace {row['trace_s']:.1f} s, compile {row['compile_s']:.1f} s, "
                f"{row['steps_per_s']:.0f} steps/s, checksum {row['checksum']:.6f}")
    medians = {v: {k: statistics.median(x[k] for x in rows if x["variant"] == v)
                   for k in ("trace_s", "compile_s", "steps_per_s")} for v in VARIANTS}
    return {"task": task, "batch": batch, "scan_steps": scan_steps, "repeats": repeats, "precision": precision,
            "devices": rows[0]["devices"], "rows": rows, "medians": medians}


def format_table(result: dict) -> str:
    med = result["medians"]
    lines = [f"{result['task']}, batch {result['batch']}, MJX ({result['precision']} physics) on {result['devices']} device(s), "
             f"medians of {result['repeats']}:",
             f"{'variant':>8} {'trace s':>8} {'compile s':>10} {'total s':>8} {'steps/s':>8}"]
    for v, m in med.items():
        lines.append(f"{v:>8} {m['trace_s']:>8.1f} {m['compile_s']:>10.1f} {m['trace_s'] + m['compile_s']:>8.1f} "
                     f"{m['steps_per_s']:>8.0f}")
    total = {v: med[v]["trace_s"] + med[v]["compile_s"] for v in med}
    for v in ("once", "shipped"):
        lines.append(f"{v} against twice: tracing x{med['twice']['trace_s'] / med[v]['trace_s']:.2f} faster, trace + "
                     f"compile {total['twice']:.1f} -> {total[v]:.1f} s (x{total['twice'] / total[v]:.2f}), steps/s "
                     f"x{med[v]['steps_per_s'] / med['twice']['steps_per_s']:.2f}")
    return "\n".join(lines)


if __name__ == "__main__":
    child_main(measure)
