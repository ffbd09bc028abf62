"""`jaxphase bench env fetch-pick-and-place|fetch-slide`: env steps/s of both physics backends vs gymnasium.

One workload for all sides: every env takes actions from a fixed table of random actions (indexed by env
and step), the observation is computed and consumed. Ours: `jit(vmap(step))` inside a `lax.scan`, per
backend and batch, compile time measured apart; gymnasium-robotics: its own env stepped in a Python loop
(one process, one core, as users run it).

MJX backends: "mjx" splits the batch over all local JAX devices (the CLI splits the CPU into one device per
core, `--cpu-devices`), "mjx-1dev" runs it on one device, "mjx-plain" is "mjx" with plain `mjx.step`,
"mjx-f32" is "mjx" with the physics in float32 ("mjx" on CPU steps it in float64: `FetchConfig.mjx_precision="auto"`).
"""

from __future__ import annotations

import os
import platform
import time
from typing import Callable

import envs.fetch  # noqa: F401  (XLA flag before JAX starts)
import jax
import jax.numpy as jnp
import numpy as np

from envs.fetch.config import FetchConfig
from envs.fetch.env import Fetch, mjx_precision
from envs.fetch.model import TASKS
from jaxphase.bench.env import time_compiled

ACTION_TABLE = 251


def _actions(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (ACTION_TABLE, 4)).astype(np.float32)


def jax_rollout(env: Fetch, batch: int, steps: int) -> Callable:
    """The bench's jitted workload: `lax.scan` of `steps` vmapped env steps from `batch` states, each env taking
    the fixed table's actions (env i at step t: entry (i + 17 t) mod 251); returns the observations' checksum."""
    table = jnp.asarray(_actions())
    ids = jnp.arange(batch)

    def run(state):
        def body(carry, t):
            state, checksum = carry
            state = jax.vmap(env.step)(state, table[(ids + 17 * t) % ACTION_TABLE])
            return (state, checksum + state.obs.sum()), None

        (_, checksum), _ = jax.lax.scan(body, (state, jnp.zeros(())), jnp.arange(steps))
        return checksum

    return jax.jit(run)


MJX_VARIANTS = {"mjx": {}, "mjx-1dev": {"mjx_devices": 1}, "mjx-plain": {"mjx_c_equality": False},
                "mjx-f32": {"mjx_precision": "float32"}}
BACKENDS = ("mujoco", *MJX_VARIANTS)


def bench_backend(task: str, backend: str, batch: int, steps: int, repeats: int) -> dict:
    """backend: "mujoco" or one of MJX_VARIANTS ("mjx" on all local devices, "mjx-1dev" on one, "mjx-plain":
    plain `mjx.step`, without C's equality term; "mjx-f32": the physics in float32, where "mjx" on CPU runs it
    in float64)."""
    if backend in MJX_VARIANTS:
        cfg = FetchConfig(task=task, backend="mjx", horizon=10**9, **MJX_VARIANTS[backend])
    else:
        cfg = FetchConfig(task=task, backend=backend, horizon=10**9)
    env = Fetch(cfg)
    state = jax.jit(jax.vmap(env.reset))(jax.random.split(jax.random.PRNGKey(0), batch))
    compile_s, run_s = time_compiled(jax_rollout(env, batch, steps), state, repeats)
    return {"backend": backend, "batch": batch, "steps_per_s": batch * steps / run_s,
            "compile_s": compile_s, "run_s": run_s}


def bench_gymnasium(task: str, steps: int) -> float:
    import contextlib
    import io

    import gymnasium as gym

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        import gymnasium_robotics  # prints a notice about the Adroit envs on import

    gym.register_envs(gymnasium_robotics)
    env = gym.make(TASKS[task].gym_id, max_episode_steps=10**9)
    env.reset(seed=0)
    table = _actions().astype(np.float64)
    t0 = time.perf_counter()
    for t in range(steps):
        env.step(table[(17 * t) % ACTION_TABLE])
    return steps / (time.perf_counter() - t0)


def bench_fetch(task: str, backends=("mujoco", "mjx", "mjx-1dev"), batches=(64, 256, 1024), steps: int = 20,
                repeats: int = 2, reference_steps: int = 2000, progress: Callable[[str], None] | None = print) -> dict:
    """Measure each backend at each batch and gymnasium-robotics; returns the `--json` object."""
    say = progress or (lambda _msg: None)
    rows = []
    for backend in backends:
        for batch in batches:
            row = bench_backend(task, backend, batch, steps, repeats)
            rows.append(row)
            say(f"  {backend:>9} batch {batch:>5}: {row['steps_per_s']:>9,.0f} steps/s (compile {row['compile_s']:.1f} s)")
    ref = bench_gymnasium(task, reference_steps)
    say(f"  gymnasium-robotics {TASKS[task].gym_id} (Python loop): {ref:,.0f} steps/s")

    def best(name):
        mine = [r for r in rows if r["backend"] == name]
        return max(mine, key=lambda r: r["steps_per_s"]) if mine else None

    top = max(rows, key=lambda r: r["steps_per_s"])
    result = {
        "task": task, "jax_steps_per_s": top["steps_per_s"], "best_backend": top["backend"], "best_batch": top["batch"],
        "reference_steps_per_s": ref, "ratio": top["steps_per_s"] / ref, "compile_s": top["compile_s"],
        "scan_steps": steps, "rows": rows,
        "machine": f"{platform.machine()}, {jax.device_count()} x {jax.devices()[0].platform}, {os.cpu_count()} cores, "
                   f"jax {jax.__version__}, XLA_FLAGS={os.environ.get('XLA_FLAGS', '')!r}",
    }
    for name in BACKENDS:
        b = best(name)
        key = name.replace("-", "_")
        result[f"{key}_steps_per_s"] = b["steps_per_s"] if b else None
        result[f"{key}_compile_s"] = b["compile_s"] if b else None
        result[f"{key}_ratio"] = b["steps_per_s"] / ref if b else None
    result["mjx_devices"] = jax.local_device_count()
    result["mjx_precision"] = mjx_precision(FetchConfig().mjx_precision)
    return result


def format_table(result: dict) -> str:
    lines = [f"Fetch {result['task']} env steps/s ({result['machine']}; lax.scan of {result['scan_steps']} steps, "
             "one step = 20 x 0.002 s)", f"{'backend':>9} {'batch':>6} {'steps/s':>10} {'compile s':>10} {'x gym':>7}"]
    ref = result["reference_steps_per_s"]
    for r in result["rows"]:
        lines.append(f"{r['backend']:>9} {r['batch']:>6} {r['steps_per_s']:>10,.0f} {r['compile_s']:>10.1f} "
                     f"{r['steps_per_s'] / ref:>7.2f}")
    lines.append(f"{'gym':>9} {1:>6} {ref:>10,.0f} {'-':>10} {1.0:>7.2f}")
    lines.append(f"best: {result['best_backend']} at batch {result['best_batch']}, {result['ratio']:.2f}x "
                 "gymnasium-robotics' single-process rate")
    if result.get("mjx_steps_per_s") and result.get("mjx_1dev_steps_per_s"):
        lines.append(f"mjx on {result['mjx_devices']} devices vs one: {result['mjx_steps_per_s']:,.0f} vs "
                     f"{result['mjx_1dev_steps_per_s']:,.0f} steps/s (best batch each), "
                     f"x{result['mjx_steps_per_s'] / result['mjx_1dev_steps_per_s']:.2f}")
    if result.get("mjx_steps_per_s") and result.get("mjx_f32_steps_per_s"):
        lines.append(f"mjx physics in {result['mjx_precision']} vs float32: {result['mjx_steps_per_s']:,.0f} vs "
                     f"{result['mjx_f32_steps_per_s']:,.0f} steps/s (best batch each), "
                     f"x{result['mjx_steps_per_s'] / result['mjx_f32_steps_per_s']:.2f}")
    return "\n".join(lines)
