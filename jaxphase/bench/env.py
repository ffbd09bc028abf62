"""`jaxphase bench env pyflags`: env steps/s of the JAX simulator (jit(vmap), lax.scan) vs the reference env.

Both sides play the same workload: blue takes actions from a fixed table of random actions, red is the
rule player inside `step`, and the observation is computed (and consumed, so XLA cannot drop it).
"""

from __future__ import annotations

import platform
import statistics
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from envs.pyflags import PyFlags, PyFlagsConfig

ACTION_TABLE = 257  # prime, so env i at step t cycles through every action


def _action_table(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.stack(
        [rng.uniform(-1, 1, ACTION_TABLE), rng.uniform(0, 1, ACTION_TABLE), rng.uniform(0, 1, ACTION_TABLE)], -1
    ).astype(np.float32)


def jax_rollout(env: PyFlags, batch: int, steps: int, step: Callable | None = None) -> Callable:
    """jit(keys -> checksum) of `steps` steps of `batch` envs (`step`: env.step, or a variant of it)."""
    table = jnp.asarray(_action_table())
    step = step or env.step

    def run(keys):
        state = jax.vmap(env.reset)(keys)
        env_ids = jnp.arange(batch)

        def body(carry, t):
            state, checksum = carry
            actions = table[(env_ids + 31 * t) % ACTION_TABLE]
            state = jax.vmap(step)(state, actions)
            return (state, checksum + state.obs.sum() + state.reward.sum()), None

        (state, checksum), _ = jax.lax.scan(body, (state, jnp.zeros(())), jnp.arange(steps))
        return checksum

    return jax.jit(run)


def time_compiled(fn: Callable, arg, repeats: int) -> tuple[float, float]:
    """(compile seconds, median run seconds) of jitted `fn(arg)`: compiled apart, one warm-up run."""
    t0 = time.perf_counter()
    compiled = fn.lower(arg).compile()
    compile_s = time.perf_counter() - t0
    compiled(arg).block_until_ready()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        compiled(arg).block_until_ready()
        times.append(time.perf_counter() - t0)
    return compile_s, statistics.median(times)


def bench_pyflags(batches=(1, 256, 4096, 16384), steps: int = 1000, repeats: int = 3,
                  reference_steps: int = 3000, progress: Callable[[str], None] | None = print) -> dict:
    """Measure both implementations; returns the figures (the `--json` object)."""
    say = progress or (lambda _msg: None)
    env = PyFlags(PyFlagsConfig(horizon=max(steps, reference_steps)))
    rows = []
    for batch in batches:
        keys = jax.random.split(jax.random.PRNGKey(0), batch)
        compile_s, run_s = time_compiled(jax_rollout(env, batch, steps), keys, repeats)
        sps = batch * steps / run_s
        rows.append({"batch": batch, "steps_per_s": sps, "compile_s": compile_s, "run_s": run_s})
        say(f"  jax batch {batch:>6}: {sps:>12,.0f} steps/s (compile {compile_s:.1f} s)")

    from envs.pyflags.reference import ReferencePyFlags

    ref = ReferencePyFlags(PyFlagsConfig(horizon=reference_steps))
    ref.reset(seed=0)
    table = _action_table()
    t0 = time.perf_counter()
    for t in range(reference_steps):
        ref.step(table[(31 * t) % ACTION_TABLE])
    ref_sps = reference_steps / (time.perf_counter() - t0)
    say(f"  reference (pymunk, Python loop): {ref_sps:,.0f} steps/s")

    best = max(rows, key=lambda r: r["steps_per_s"])
    return {
        "jax_steps_per_s": best["steps_per_s"],
        "best_batch": best["batch"],
        "reference_steps_per_s": ref_sps,
        "ratio": best["steps_per_s"] / ref_sps,
        "compile_s": best["compile_s"],
        "scan_steps": steps,
        "batches": rows,
        "machine": f"{platform.machine()}, {jax.device_count()} x {jax.devices()[0].platform}, "
                   f"{__import__('os').cpu_count()} cores, jax {jax.__version__}",
    }


# The profile's cumulative steps: each adds one part of env.step to the one before; the last is env.step's work.
# physics first (the moves, fire, deaths and flags), then the collisions one by one, the rule player, the frames
PROFILE_PARTS = ("physics", "tank_tank", "push_out_static", "separate_pinned", "bullets", "rules", "observation")


def partial_step(env: PyFlags, parts: tuple[str, ...]) -> Callable:
    """env.step doing only `parts` (of PROFILE_PARTS, or a group of dynamics.STEP_PARTS such as "collisions";
    red stands still without "rules"; the frames stay as they are without "observation"): the profile's
    stand-in, with env.step's shapes."""
    from envs.pyflags import dynamics, observation

    wanted = set(parts) | {name for group in parts for name in dynamics.STEP_PARTS.get(group, ())}
    skip = frozenset(name for names in dynamics.STEP_PARTS.values() for name in names if name not in wanted)
    if "physics" not in parts:
        raise ValueError("the profile's steps all include physics")

    def step(state, action):
        arena = env.arena()
        game = state.pipeline_state
        red = env.opponent_action(game, arena) if "rules" in parts else jnp.zeros((3,), action.dtype)
        actions = jnp.stack([env.game_action(action.astype(red.dtype)), red])
        draws = dynamics.step_draws(game.key, game.t, env.config)
        game, reward = dynamics.step_game(game, actions, draws, arena, env.config, skip=skip)
        if "observation" in parts:
            game = game.replace(frames=observation.push_frame(game.frames, observation.frame(game, arena, env.config)))
        return state.replace(pipeline_state=game, obs=game.frames.reshape(-1), reward=reward)

    return step


def profile_pyflags(batch: int = 4096, steps: int = 1000, repeats: int = 3,
                    progress: Callable[[str], None] | None = print) -> dict:
    """Time per env step of env.step built up part by part (PROFILE_PARTS), at one batch size; each part's
    cost is the difference to the step before it. Also env.step itself, which the last row must match."""
    say = progress or (lambda _msg: None)
    env = PyFlags(PyFlagsConfig(horizon=steps))
    keys = jax.random.split(jax.random.PRNGKey(0), batch)
    rows, before = [], 0.0
    for i in range(len(PROFILE_PARTS)):
        parts = PROFILE_PARTS[: i + 1]
        _, run_s = time_compiled(jax_rollout(env, batch, steps, partial_step(env, parts)), keys, repeats)
        ns = 1e9 * run_s / (batch * steps)
        rows.append({"part": parts[-1], "cumulative_ns_per_step": ns, "ns_per_step": ns - before})
        say(f"  + {parts[-1]:16} {ns:8.1f} ns/step cumulative ({ns - before:+.1f})")
        before = ns
    _, run_s = time_compiled(jax_rollout(env, batch, steps), keys, repeats)
    full = 1e9 * run_s / (batch * steps)
    say(f"  env.step          {full:8.1f} ns/step ({1e9 / full:,.0f} steps/s)")
    for r in rows:
        r["share"] = r["ns_per_step"] / before
    return {"batch": batch, "scan_steps": steps, "parts": rows, "env_step_ns": full, "env_steps_per_s": 1e9 / full}


def format_profile(result: dict) -> str:
    lines = [f"PyFlags env.step by part (batch {result['batch']}, lax.scan of {result['scan_steps']} steps; each "
             f"row adds one part)", f"  {'part':16} {'ns/step':>9} {'share':>7} {'cumulative':>11}"]
    for r in result["parts"]:
        lines.append(f"  {r['part']:16} {r['ns_per_step']:9.1f} {100 * r['share']:6.1f}% "
                     f"{r['cumulative_ns_per_step']:11.1f}")
    lines.append(f"  {'env.step':16} {result['env_step_ns']:9.1f} {'':>7} ({result['env_steps_per_s']:,.0f} steps/s)")
    return "\n".join(lines)


def format_table(result: dict) -> str:
    lines = [f"PyFlags env steps/s ({result['machine']}; lax.scan of {result['scan_steps']} steps)",
             f"{'batch':>8} {'steps/s':>14} {'compile s':>10}"]
    for r in result["batches"]:
        lines.append(f"{r['batch']:>8} {r['steps_per_s']:>14,.0f} {r['compile_s']:>10.1f}")
    lines.append(f"{'ref':>8} {result['reference_steps_per_s']:>14,.0f} {'-':>10}")
    lines.append(f"ratio (best JAX batch {result['best_batch']} / reference): {result['ratio']:,.0f}x")
    return "\n".join(lines)
