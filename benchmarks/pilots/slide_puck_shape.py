"""FetchSlide's puck, a true cylinder (shipped) against the 16-sided convex prism it was until 2026-12-15.

MJX 3.11 has no cylinder-box collision: the shipped model adds one (`envs/fetch/mjx_colliders.py`); before,
the puck was a convex prism mesh where it met the fingers, which MJX collides with its general convex
routine. For each shape this runs, in a fresh process with the CPU split into one JAX device per core
(`JAXPHASE_CPU_DEVICES`): the slide demonstrator over `--episodes` MJX episodes (compiled first, the second
call timed) and over `--c-episodes` MuJoCo C episodes, both from the same reset seeds. It prints a table
and each shape's MJX speed as a ratio to the prism's.

    python benchmarks/pilots/slide_puck_shape.py
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

SHAPES = ("cylinder", "prism16", "prism8")


def _prism_spec(sides: int):
    """`model.build_spec` with Slide's puck made a `sides`-gon prism mesh (the cylinder's size, mass and
    inertia) and no margins: the puck of the model before `mjx_colliders.py`."""
    import mujoco
    import numpy as np

    import envs.fetch.model as model

    build = model.build_spec

    def build_spec(task):
        spec = build(task)
        if task.name != "slide":
            return spec
        puck = spec.geom("object0")
        radius, half_height, mass = float(puck.size[0]), float(puck.size[1]), float(puck.mass)
        angles = 2.0 * np.pi * np.arange(sides) / sides
        ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], -1)
        mesh = spec.add_mesh()
        mesh.name = "object0_prism"
        mesh.uservert = np.concatenate([np.c_[ring, np.full(sides, z)] for z in (-half_height, half_height)]
                                       ).reshape(-1).tolist()
        puck.type, puck.meshname = mujoco.mjtGeom.mjGEOM_MESH, mesh.name
        body = spec.body("object0")
        body.explicitinertial, body.mass = True, mass
        body.ipos, body.iquat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
        side = mass * (3.0 * radius**2 + (2.0 * half_height) ** 2) / 12.0
        body.inertia = [side, side, 0.5 * mass * radius**2]
        for geom in spec.geoms:  # MJX has no mesh margins: the fingers' 1 mm (edit 1) goes, as it did then
            geom.margin = 0.0
        return spec

    return build_spec


def child(shape: str, episodes: int, c_episodes: int) -> dict:
    import envs.fetch.model as model

    if shape != "cylinder":
        model.build_spec = _prism_spec(int(shape.removeprefix("prism")))  # read when the model is first built
    import jax
    import jax.numpy as jnp

    from envs.fetch import make_fetch, rules

    out = {"shape": shape, "devices": jax.device_count(),
           "puck_geom_type": int(model.build_model("slide").geom("object0").type[0])}
    for backend, n in (("mjx", episodes), ("mujoco", c_episodes)):
        env = make_fetch("slide", backend=backend)

        def run(keys, env=env):
            state = jax.vmap(env.reset)(keys)
            step = lambda s, _: (jax.vmap(env.step)(s, rules.RULES["slide"](s.obs)), None)
            return jax.lax.scan(step, state, None, length=env.horizon)[0].metrics["step_success"]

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
    p.add_argument("--shapes", nargs="+", default=["cylinder", "prism16"],
                   help=f"puck shapes to compare, first is the reference of the ratios; from {', '.join(SHAPES)}")
    p.add_argument("--episodes", type=int, default=208, help="MJX episodes per shape")
    p.add_argument("--c-episodes", type=int, default=1000, help="MuJoCo C episodes per shape")
    p.add_argument("--cpu-devices", type=int, default=len(os.sched_getaffinity(0)))
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    bad = [s for s in args.shapes if s not in SHAPES]
    if bad or args.episodes < 1 or args.c_episodes < 1 or args.cpu_devices < 1:
        p.error(f"--shapes must be among {', '.join(SHAPES)} (got {bad}); --episodes, --c-episodes, "
                "--cpu-devices must be >= 1")
    if args.child:
        print("RESULT " + json.dumps(child(args.shapes[0], args.episodes, args.c_episodes)), flush=True)
        return 0
    env = {**os.environ, "JAXPHASE_CPU_DEVICES": str(args.cpu_devices)}
    rows = []
    for shape in args.shapes:
        print(f"{shape}: running (an MJX compile of about a minute)...", file=sys.stderr, flush=True)
        proc = subprocess.run([sys.executable, __file__, "--child", "--shapes", shape, "--episodes",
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
    print(f"{'shape':>9} {'MJX steps/s':>12} {'x ' + args.shapes[0]:>11} {'compile s':>10} {'MJX success':>12} "
          f"{'C success':>10}")
    for r in rows:
        m, c = r["mjx"], r["mujoco"]
        print(f"{r['shape']:>9} {m['steps_per_s']:>12.1f} {m['steps_per_s'] / base:>11.2f} {m['compile_s']:>10.1f} "
              f"{m['success']:>12.3f} {c['success']:>10.3f}")
    print("RESULT " + json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    sys.exit(main())
