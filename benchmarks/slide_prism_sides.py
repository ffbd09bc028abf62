"""FetchSlide's puck prism (envs/fetch/model.py, edit 6): MJX speed and demonstrator success by side count.

MJX has no cylinder-box collision, so the puck is a convex prism where it meets the fingers. More sides are
rounder but cost MJX's convex collision time. For each side count this runs, in a fresh process with the
CPU split into one JAX device per core (`JAXPHASE_CPU_DEVICES`): the slide demonstrator over `--episodes`
MJX episodes (compiled first, the second call timed) and over `--c-episodes` MuJoCo C episodes, both from
the same reset seeds. It prints a table and the speed ratio of each side count to the first.

    python benchmarks/slide_prism_sides.py --sides 16 8
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time


def child(sides: int, episodes: int, c_episodes: int) -> dict:
    import envs.fetch.model as model

    model.PRISM_SIDES = sides  # read when the model is built, below
    import jax
    import jax.numpy as jnp

    from envs.fetch import make_fetch, rules

    out = {"sides": sides, "devices": jax.device_count()}
    for backend, n in (("mjx", episodes), ("mujoco", c_episodes)):
        env = make_fetch("slide", backend=backend)

        def run(keys, env=env):
            state = jax.vmap(env.reset)(keys)
            step = lambda s, _: (jax.vmap(env.step)(s, rules.RULES["slide"](s.obs)), None)
            return jax.lax.scan(step, state, None, length=env.horizon)[0].metrics["success"]

        run = jax.jit(run)
        keys = jax.random.split(jax.random.PRNGKey(0), n)
        t0 = time.perf_counter()
        success = jax.block_until_ready(run(keys))
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        jax.block_until_ready(run(keys))
        timed = time.perf_counter() - t0
        out[backend] = {"episodes": n, "success": float(jnp.mean(success)), "steps_per_s": n * env.horizon / timed,
                        "compile_s": first - timed}
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sides", type=int, nargs="+", default=[16, 8])
    p.add_argument("--episodes", type=int, default=208, help="MJX episodes per side count")
    p.add_argument("--c-episodes", type=int, default=1000, help="MuJoCo C episodes per side count")
    p.add_argument("--cpu-devices", type=int, default=len(os.sched_getaffinity(0)))
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    bad = [s for s in args.sides if s < 3]
    if bad or args.episodes < 1 or args.c_episodes < 1 or args.cpu_devices < 1:
        p.error(f"--sides must be integers >= 3 (got {bad}); --episodes, --c-episodes, --cpu-devices >= 1")
    if args.child:
        print("RESULT " + json.dumps(child(args.sides[0], args.episodes, args.c_episodes)), flush=True)
        return 0
    env = {**os.environ, "JAXPHASE_CPU_DEVICES": str(args.cpu_devices)}
    rows = []
    for sides in args.sides:
        print(f"sides {sides}: running (an MJX compile of about a minute)...", file=sys.stderr, flush=True)
        proc = subprocess.run([sys.executable, __file__, "--child", "--sides", str(sides), "--episodes",
                               str(args.episodes), "--c-episodes", str(args.c_episodes)],
                              capture_output=True, text=True, env=env)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode or not lines:
            print(proc.stderr[-3000:], file=sys.stderr)
            return 1
        rows.append(json.loads(lines[-1].removeprefix("RESULT ")))
    base = rows[0]["mjx"]["steps_per_s"]
    print(f"FetchSlide demonstrator, MJX on {rows[0]['devices']} device(s), {args.episodes} MJX / "
          f"{args.c_episodes} C episodes, same reset seeds")
    print(f"{'sides':>5} {'MJX steps/s':>12} {'x first':>8} {'compile s':>10} {'MJX success':>12} {'C success':>10}")
    for r in rows:
        m, c = r["mjx"], r["mujoco"]
        print(f"{r['sides']:>5} {m['steps_per_s']:>12.1f} {m['steps_per_s'] / base:>8.2f} {m['compile_s']:>10.1f} "
              f"{m['success']:>12.3f} {c['success']:>10.3f}")
    print("RESULT " + json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    sys.exit(main())
