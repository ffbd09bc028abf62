"""What FetchSlide's finger-puck collisions cost in MJX: our cylinder-box routine against the convex prism.

Two measurements, side by side in one run:

1. The collision routine alone, `jit(vmap)` over `--pairs` geometry pairs (64 envs x 20 substeps by
   default): a finger box against the puck's true cylinder (`envs/fetch/mjx_colliders.py`, shipped),
   against a prism of the puck's size at each `--sides` count (MJX's general convex-convex separating-axis
   routine, `_convex_convex`: the model until 2026-12-15), and against a box of the puck's size (MJX's
   box-box routine) for scale. Median of `--repeats` calls.
2. The Slide MJX env step (20 substeps, the slide demonstrator acting, from `--batch` resets) on one
   device, each in a fresh process: the shipped model, and the same model with the puck made
   collision-free for the fingers (no finger-puck contacts: not a usable model, only the cost of those two
   pairs). The first call (compile and one step) is apart; then the median of `--steps` steps.

    python benchmarks/pilots/slide_collision_cost.py
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np


def collision_times(sides: list[int], pairs: int, repeats: int) -> dict:
    import envs.fetch  # noqa: F401  (XLA flag)
    import jax
    import jax.numpy as jnp
    import mujoco
    from mujoco.mjx._src import collision_convex, mesh
    from mujoco.mjx._src.collision_types import ConvexInfo, GeomInfo

    import envs.fetch.model as fm
    from envs.fetch import mjx_colliders

    finger = jnp.array(fm.build_spec(fm.TASKS["slide"]).geom("robot0:r_gripper_finger_link").size, jnp.float32)
    eye = jnp.eye(3, dtype=jnp.float32)
    pos = jnp.asarray(np.random.default_rng(0).normal(0, 0.03, (pairs, 3)), jnp.float32)

    def box(p, size):
        b = mesh.box(GeomInfo(pos=p[None], mat=eye[None], size=size[None]))
        b = jax.tree.map(lambda x: x[0] if x.ndim and x.shape[0] == 1 else x, b)
        return b.replace(pos=p, mat=eye, size=size)

    def prism(n: int):
        angles = 2.0 * np.pi * np.arange(n) / n
        ring = np.stack([0.025 * np.cos(angles), 0.025 * np.sin(angles)], -1)
        spec = mujoco.MjSpec()
        prism_mesh = spec.add_mesh()
        prism_mesh.name = "prism"
        prism_mesh.uservert = np.concatenate([np.c_[ring, np.full(n, z)] for z in (-0.02, 0.02)]).reshape(-1).tolist()
        geom = spec.worldbody.add_geom()
        geom.type, geom.meshname = mujoco.mjtGeom.mjGEOM_MESH, prism_mesh.name
        return mesh.convex(spec.compile(), 0)

    def median_ms(fn) -> float:
        f = jax.jit(jax.vmap(fn))
        jax.block_until_ready(f(pos))
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            jax.block_until_ready(f(pos))
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts) * 1e3)

    out = {"box-cylinder": median_ms(lambda p: mjx_colliders.cylinder_box_local(
        jnp.float32(0.025), jnp.float32(0.02), p, eye, finger))}
    for n in sides:
        c = prism(n)
        info = ConvexInfo(jnp.zeros(3), eye, jnp.zeros(3), c.vert, c.face, c.face_normal, c.edge, c.edge_face_normal)
        out[f"box-prism{n}"] = median_ms(lambda p, info=info: collision_convex._convex_convex(box(p, finger), info))
    puck_box = jnp.array([0.025, 0.025, 0.02], jnp.float32)
    out["box-box"] = median_ms(lambda p: collision_convex._box_box(box(p, finger), box(jnp.zeros(3), puck_box)))
    return out


def step_speed(puck_collides: bool, batch: int, steps: int) -> dict:
    import envs.fetch  # noqa: F401  (XLA flag)
    import jax

    from envs.fetch import rules
    from envs.fetch.config import FetchConfig
    from envs.fetch.env import Fetch
    from envs.fetch.model import FINGER_BIT, build_model

    model = build_model("slide")  # cached: the env below steps this same (edited) model
    if not puck_collides:  # the puck keeps its plane bits, loses the fingers'
        g = model.geom("object0").id
        model.geom_conaffinity[g] &= ~FINGER_BIT
    env = Fetch(FetchConfig(task="slide", backend="mjx", mjx_devices=1))
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    step = jax.jit(lambda s: jax.vmap(env.step)(s, rules.RULES["slide"](s.obs)))
    t0 = time.perf_counter()
    state = jax.block_until_ready(step(state))
    compile_s = time.perf_counter() - t0
    ts = []
    for _ in range(steps):
        t0 = time.perf_counter()
        state = jax.block_until_ready(step(state))
        ts.append(time.perf_counter() - t0)
    return {"steps_per_s": batch / float(np.median(ts)), "compile_s": compile_s}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sides", type=int, nargs="+", default=[16, 12, 8])
    p.add_argument("--pairs", type=int, default=64 * 20)
    p.add_argument("--repeats", type=int, default=30)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--steps", type=int, default=10, help="timed env steps per model (median)")
    p.add_argument("--child", choices=["collision", "with-puck", "without-puck"], help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child == "collision":
        print(json.dumps(collision_times(args.sides, args.pairs, args.repeats)))
        return 0
    if args.child:
        print(json.dumps(step_speed(args.child == "with-puck", args.batch, args.steps)))
        return 0

    def child(which: str) -> dict:
        cmd = [sys.executable, __file__, "--child", which, "--sides", *map(str, args.sides), "--pairs",
               str(args.pairs), "--repeats", str(args.repeats), "--batch", str(args.batch), "--steps", str(args.steps)]
        print(f"... {which}", flush=True)
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode:
            sys.stderr.write(run.stderr[-3000:])
            raise SystemExit(f"child {which} failed (exit {run.returncode})")
        return json.loads(run.stdout.strip().splitlines()[-1])

    coll = child("collision")
    print(f"\nMJX collision routine, {args.pairs} pairs, jit(vmap), median of {args.repeats}:")
    for name, ms in coll.items():
        print(f"  {name:13s} {ms:8.2f} ms   x{ms / coll['box-box']:.1f} box-box")
    on, off = child("with-puck"), child("without-puck")
    print(f"\nSlide MJX env step, batch {args.batch}, one device, median of {args.steps}:")
    print(f"  shipped model            {on['steps_per_s']:7.1f} steps/s (compile {on['compile_s']:.1f} s)")
    print(f"  no finger-puck contacts  {off['steps_per_s']:7.1f} steps/s (compile {off['compile_s']:.1f} s)")
    print(f"  ratio x{off['steps_per_s'] / on['steps_per_s']:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
