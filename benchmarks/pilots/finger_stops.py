"""Where float32 MJX and MuJoCo C part before contact: the finger joint stops, and float64 physics (FetchSlide).

In FetchSlide the blocked fingers rest on their closed joint stop (gymnasium puts them back at 0 after
every step), and the stop's limit row switches on and off from substep to substep, decided by the sign of a
distance near 0 that float32 (MJX) and float64 (C) round apart. This runs the parity tests' batch (8
open-loop probes with the gripper away from the puck, 20 steps, then the demonstrator's episodes; the
same code as `tests/test_fetch_parity.py`) three times, each in a fresh process: MJX's physics in float32
with the shipped model, in float32 with the finger joints' limits removed (`jnt_limited = 0`; not a usable
model, only the test of the cause), and in float64 with the shipped model (`FetchConfig.mjx_precision`, the
CPU default since 2026-12-16; the state is float32 between env steps in both backends). It prints, side by
side, the MJX-vs-C grip gap per probe, the grip against gymnasium, the demonstrator's success in each
backend, and the ratios of the worst gaps.

    python benchmarks/pilots/finger_stops.py [--env fetch-slide] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


SETTINGS = {"float32": (True, "float32"), "float32-unlimited": (False, "float32"), "float64": (True, "float64")}


def measure(task: str, limited: bool, precision: str) -> dict:
    """One setting, in this process (MJX over 2 CPU devices; must run before JAX starts)."""
    os.environ["JAXPHASE_CPU_DEVICES"] = "2"
    sys.path[:0] = [REPO, os.path.join(REPO, "tests")]
    import fetch_support as fs
    import numpy as np

    from envs.fetch.model import build_model

    fs.MJX_PRECISION = precision
    model = build_model(task)  # cached per process: every user below gets this object
    fingers = [model.joint(n).id for n in fs.FINGER_JOINTS]
    if not limited:
        model.jnt_limited[fingers] = 0
    starts, actions = fs.probe_start_states(task), fs.probe_actions(task)
    gym = fs.gym_probe_grip(task, starts, actions)
    switches = fs.finger_stop_switches(task, starts, actions).tolist()
    out = {"limited": limited, "precision": precision, "stop_switches": switches}
    grips = {}
    for backend in ("mujoco", "mjx"):
        t0 = time.perf_counter()
        batch = fs.jax_batch(task, backend)
        grips[backend] = batch["probe_obs"][:, :fs.PROBE_STEPS, 6:9]
        out[backend] = {"grip_vs_gym_mm": float(np.abs(grips[backend] - gym).max() * 1000),
                        "success": float(batch["success"][:, -1].mean()), "episodes": int(len(batch["success"])),
                        "seconds": time.perf_counter() - t0}
    out["mjx_vs_c_m"] = np.abs(grips["mjx"] - grips["mujoco"]).max(axis=(1, 2)).tolist()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="fetch-slide", choices=("fetch-slide", "fetch-pick-and-place"))
    parser.add_argument("--json", action="store_true", help="print the figures as one JSON object")
    parser.add_argument("--_one", choices=tuple(SETTINGS), help=argparse.SUPPRESS)
    args = parser.parse_args()
    args.task = args.env.removeprefix("fetch-")
    if args._one:
        print(json.dumps(measure(args.task, *SETTINGS[args._one])))
        return
    rows = {}
    for setting in SETTINGS:
        print(f"{args.task}, MJX {setting}: running (about 2 minutes)...", file=sys.stderr, flush=True)
        proc = subprocess.run([sys.executable, __file__, "--env", args.env, "--_one", setting], cwd=REPO,
                              capture_output=True, text=True)
        if proc.returncode:
            sys.exit(f"the {setting} run failed:\n{proc.stderr[-3000:]}")
        rows[setting] = json.loads(proc.stdout.strip().splitlines()[-1])
    worst = {s: max(r["mjx_vs_c_m"]) for s, r in rows.items()}
    ratio = lambda a, b: a / b if b else None  # noqa: E731  (None: b is exactly 0)
    ratios = {"float32_over_unlimited": ratio(worst["float32"], worst["float32-unlimited"]),
              "float32_over_float64": ratio(worst["float32"], worst["float64"])}
    if args.json:
        print(json.dumps({"task": args.task, **rows, "ratios_worst_gap": ratios}))
        return
    print(f"{args.task}: MJX (2 devices) vs MuJoCo C, {len(rows['float32']['mjx_vs_c_m'])} probes x 20 steps")
    print(f"{'MJX physics':>17} {'stop switches per probe':>34} {'MJX vs C per probe (m)':>70}")
    for s, r in rows.items():
        gaps = " ".join(f"{g:.1e}" for g in r["mjx_vs_c_m"])
        print(f"{s:>17} {str(r['stop_switches']):>34} {gaps:>70}")
    print(f"{'':>17} {'grip vs gym C / MJX (mm)':>26} {'success C (episodes)':>22} {'success MJX (episodes)':>24}")
    for s, r in rows.items():
        c, m = r["mujoco"], r["mjx"]
        print(f"{s:>17} {c['grip_vs_gym_mm']:>12.3f} / {m['grip_vs_gym_mm']:<11.3f} "
              f"{c['success']:>13.3f} ({c['episodes']}) {m['success']:>15.3f} ({m['episodes']})")
    print(f"worst MJX-vs-C gap: float32 {worst['float32']:.2e} m, float32 without the stops "
          f"{worst['float32-unlimited']:.2e} m (x{ratios['float32_over_unlimited'] or 0:.1f} smaller), "
          + (f"float64 {worst['float64']:.2e} m (x{ratios['float32_over_float64']:.0f} smaller)" if worst["float64"]
             else "float64 0 m (the same float32 states in every probe)"))


if __name__ == "__main__":
    main()
