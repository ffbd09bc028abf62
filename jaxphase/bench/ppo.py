"""`jaxphase bench ppo`: our PPO, Brax's PPO and (if installed) Stable-Baselines3's PPO, side by side.

Per env (`--env`: `pyflags`, against the red rule player; `pyflags-reach`: alone, dense reward, where every trainer
learns): same budget, same network (separate actor and critic MLPs, tanh), same batch (num_envs x
unroll_length per update, split in num_minibatches, update_epochs passes), observation normalisation on for
all (ours: `ppo.normalize_observations`, Brax: `normalize_observations=True`, SB3: `VecNormalize` without
reward scaling). Ours and Brax's run the JAX simulator. SB3 runs our JAX env through its VecEnv view
(`envs.sb3.SB3VecEnv`) and, on `pyflags`, also the pymunk reference env in a `DummyVecEnv` (what an SB3
user had before). Returns at equal steps: each trainer's final policy, its mode, over the same 16 episodes'
worth of evaluation on the JAX env. Also measures the machine's f32 matmul peak in the same process and the
fraction of it our training loop achieves.
"""

from __future__ import annotations

import functools
import math
import statistics
import time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from envs.registration import make_jax_env
from jaxphase.bench.sb3_logging import without_log_folder
from jaxphase.config import config_from_dict
from jaxphase.onpolicy.train import make_train


def matmul_peak(n: int = 2048, repeats: int = 5) -> float:
    """Median f32 FLOP/s of an n x n matmul under jit on this machine."""
    a = jax.random.normal(jax.random.PRNGKey(0), (n, n))
    f = jax.jit(lambda x: x @ x)
    f(a).block_until_ready()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f(a).block_until_ready()
        times.append(time.perf_counter() - t)
    return 2 * n**3 / statistics.median(times)


def _flops_per_env_step(obs: int, hidden: tuple[int, ...], actions: int, epochs: int) -> float:
    """Dense-layer FLOPs per collected transition: rollout (actor+critic, and the critic on the next obs)
    plus update_epochs x (forward + backward ~ 3 forwards)."""
    def tower(out: int) -> float:
        widths = (obs, *hidden, out)
        return sum(2 * a * b for a, b in zip(widths[:-1], widths[1:]))
    actor, critic = tower(actions), tower(1)
    return (actor + critic) + critic + epochs * 3 * (actor + critic)


ENVS = ("pyflags", "pyflags-reach")
EVAL_EPISODES = 16


def ppo_config(task: str, steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int, unroll: int,
               minibatches: int, epochs: int, chunk_iterations: int = 10):
    """Our PPO's config for the benchmark's settings (the same in the timing and in the profile)."""
    return config_from_dict({
        "env": {"name": task, "horizon": horizon},
        "network": {"hidden": list(hidden), "shared": False},
        "ppo": {"total_steps": steps, "num_envs": num_envs, "unroll_length": unroll, "num_minibatches": minibatches,
                "update_epochs": epochs, "ent_coef": 0.01, "normalize_observations": True},
        "run": {"chunk_iterations": chunk_iterations},
    })


def _ours(task: str, steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int, unroll: int,
          minibatches: int, epochs: int, say: Callable) -> dict:
    cfg = ppo_config(task, steps, horizon, hidden, num_envs, unroll, minibatches, epochs)
    trainer = make_train(cfg)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    chunk = jax.jit(trainer.chunk)
    t = time.perf_counter()
    state, m = chunk(state)
    jax.block_until_ready(m)
    compile_s = time.perf_counter() - t  # includes the first chunk's run
    chunks = max(1, cfg.iterations // cfg.run.chunk_iterations - 1)
    t = time.perf_counter()
    for _ in range(chunks):
        state, m = chunk(state)
    jax.block_until_ready(state.params)
    sps = chunks * cfg.run.chunk_iterations * cfg.ppo.batch_size / (time.perf_counter() - t)
    from jaxphase.evaluate import evaluate_policy

    ret = evaluate_policy(trainer, (state.params, state.obs_stats), episodes=EVAL_EPISODES, seed=1).mean_return
    say(f"  ours:        {sps:,.0f} steps/s, final return {ret:+.3f} (compile {compile_s:.1f} s)")
    return {"sps": sps, "return": ret, "compile_s": compile_s}


def _brax(task: str, steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int, unroll: int,
          minibatches: int, epochs: int, say: Callable) -> dict:
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import train as brax_ppo

    seqs = num_envs  # sequences of `unroll` steps per update, as ours
    log = []
    make = functools.partial(ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=hidden,
                             value_hidden_layer_sizes=hidden)
    brax_ppo.train(
        environment=make_jax_env(task, horizon=horizon), num_timesteps=steps, episode_length=horizon,
        num_envs=num_envs, unroll_length=unroll, batch_size=seqs // minibatches, num_minibatches=minibatches,
        num_updates_per_batch=epochs, entropy_cost=0.01, discounting=0.99, gae_lambda=0.95, learning_rate=3e-4,
        clipping_epsilon=0.2, normalize_observations=True, network_factory=make, num_evals=4,
        num_eval_envs=EVAL_EPISODES, seed=0, progress_fn=lambda step, metrics: log.append(dict(metrics)),
    )
    trained = [m for m in log if "training/sps" in m]
    sps = float(trained[-1]["training/sps"]) if trained else math.nan  # the last epoch: compile excluded
    ret = float(log[-1]["eval/episode_reward"])
    say(f"  brax:        {sps:,.0f} steps/s, final return {ret:+.3f}")
    return {"sps": sps, "return": ret}


def _sb3_policy_return(model, norm, task: str, horizon: int) -> float:
    """Mean return of SB3's deterministic policy over EVAL_EPISODES episodes of the JAX env (one batch)."""
    from envs.sb3 import SB3VecEnv

    venv = SB3VecEnv(make_jax_env(task, horizon=horizon), EVAL_EPISODES, seed=1)
    obs = venv.reset()
    total, alive = np.zeros(EVAL_EPISODES), np.ones(EVAL_EPISODES, bool)
    for _ in range(horizon):
        action, _ = model.predict(norm.normalize_obs(obs), deterministic=True)
        obs, reward, done, _ = venv.step(action)
        total += reward * alive
        alive &= ~done
        if not alive.any():
            break
    return float(total.mean())


def _sb3(task: str, view: str, steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int, unroll: int,
         minibatches: int, epochs: int, say: Callable) -> dict | None:
    """SB3's PPO on `view` = "jax" (our env through `SB3VecEnv`) or "reference" (pymunk, `DummyVecEnv`)."""
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    except ImportError:
        say("  sb3:         not installed (pip install -e '.[dev]'), skipped")
        return None
    from envs.pyflags import PyFlagsConfig
    from envs.pyflags.reference import ReferencePyFlags
    from envs.sb3 import SB3VecEnv

    torch.set_num_threads(2)
    if view == "jax":
        venv = VecMonitor(SB3VecEnv(make_jax_env(task, horizon=horizon), num_envs, seed=0))
    else:
        venv = make_vec_env(lambda: ReferencePyFlags(PyFlagsConfig(horizon=horizon)), n_envs=num_envs, seed=0)
    norm = VecNormalize(venv, norm_obs=True, norm_reward=False)
    model = PPO("MlpPolicy", norm, n_steps=unroll, batch_size=num_envs * unroll // minibatches, n_epochs=epochs,
                ent_coef=0.01, learning_rate=3e-4, gamma=0.99, gae_lambda=0.95, clip_range=0.2, seed=0, verbose=0,
                policy_kwargs={"net_arch": {"pi": list(hidden), "vf": list(hidden)}, "activation_fn": torch.nn.Tanh})
    without_log_folder(model)
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    sps = steps / (time.perf_counter() - t)
    ret = _sb3_policy_return(model, norm, task, horizon)
    say(f"  sb3 ({view + ')':10} {sps:,.0f} steps/s, final return {ret:+.3f} ({steps:,} steps)")
    return {"sps": sps, "return": ret, "steps": steps}


def _bench_env(task: str, steps: int, sb3_steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int,
                unroll: int, minibatches: int, epochs: int, say: Callable, rounds: int = 1) -> dict:
    args = (horizon, tuple(hidden), num_envs, unroll, minibatches, epochs, say)
    say(f"{task}: {steps:,} steps, network {tuple(hidden)} tanh (actor and critic), batch {num_envs} x {unroll}, "
        f"{minibatches} minibatches x {epochs} epochs, observations normalised")
    # rounds > 1: ours and Brax in turns, so that each ratio pairs two runs a few seconds apart (the machine's
    # speed moves by more than the gap between the trainers from one minute to the next)
    pairs = []
    for i in range(rounds):
        if rounds > 1:
            say(f"  round {i + 1} of {rounds}")
        pairs.append((_ours(task, steps, *args), _brax(task, steps, *args)))
    ours, brax = pairs[0]
    paired = [o["sps"] / b["sps"] for o, b in pairs]
    sb3 = _sb3(task, "jax", sb3_steps, *args)
    ref = _sb3(task, "reference", sb3_steps, *args) if task == "pyflags" else None
    get = lambda r, k: r[k] if r else None
    ratio = lambda a, b: a / b if a and b else None
    return {
        "ours_sps": statistics.median(o["sps"] for o, _ in pairs), "brax_sps": statistics.median(b["sps"] for _, b in pairs),
        "sb3_sps": get(sb3, "sps"), "sb3_reference_sps": get(ref, "sps"),
        "ours_sps_rounds": [o["sps"] for o, _ in pairs], "brax_sps_rounds": [b["sps"] for _, b in pairs],
        "ours_vs_brax_rounds": paired,
        "ours_return": ours["return"], "brax_return": brax["return"], "sb3_return": get(sb3, "return"),
        "sb3_reference_return": get(ref, "return"),
        "ours_vs_brax_sps": statistics.median(paired), "ours_vs_sb3_sps": ratio(ours["sps"], get(sb3, "sps")),
        "sb3_jax_vs_reference_sps": ratio(get(sb3, "sps"), get(ref, "sps")),
        "steps": steps, "sb3_steps": sb3_steps, "ours_compile_s": ours["compile_s"],
    }


def bench_ppo(steps: int = 204_800, sb3_steps: int | None = None, horizon: int = 512, hidden=(64, 64),
              num_envs: int = 32, unroll: int = 64, minibatches: int = 4, epochs: int = 4,
              envs: tuple[str, ...] = ENVS, progress: Callable[[str], None] | None = print, rounds: int = 1) -> dict:
    """{"envs": {env name: figures}} for each of `envs`, plus the matmul peak and our share of it (on the first).
    With `rounds` > 1 ours and Brax train that many times in turns; steps/s are the medians and ours / Brax the
    median of the rounds' paired ratios (each round's figures under `*_rounds`)."""
    say = progress or (lambda _m: None)
    for name in envs:
        if name not in ENVS:
            raise ValueError(f"env={name!r}: allowed values are {list(ENVS)}")
    peak = matmul_peak()
    say(f"f32 matmul peak (2048^3, jit): {peak / 1e9:,.1f} GFLOP/s")
    result: dict = {"matmul_peak_gflops": peak / 1e9, "envs": {}}
    for name in envs:
        result["envs"][name] = _bench_env(name, steps, sb3_steps or steps, horizon, tuple(hidden), num_envs, unroll,
                                            minibatches, epochs, say, rounds)
    first = result["envs"][envs[0]]
    flops = _flops_per_env_step(136, tuple(hidden), 3, epochs) * first["ours_sps"]
    result.update({"ours_gflops": flops / 1e9, "ours_peak_fraction": flops / peak})
    return result


def format_table(r: dict) -> str:
    def cell(x, fmt):
        return "-" if x is None else format(x, fmt)

    lines = []
    for name, t in r["envs"].items():
        lines += [f"{name}", f"  {'':16} {'steps/s':>12} {'final return':>13}",
                  f"  {'ours':16} {t['ours_sps']:>12,.0f} {t['ours_return']:>+13.3f}",
                  f"  {'brax':16} {t['brax_sps']:>12,.0f} {t['brax_return']:>+13.3f}",
                  f"  {'sb3 (jax env)':16} {cell(t['sb3_sps'], '>12,.0f')} {cell(t['sb3_return'], '>+13.3f')}"]
        if t["sb3_reference_sps"] is not None:
            lines.append(f"  {'sb3 (reference)':16} {t['sb3_reference_sps']:>12,.0f} {t['sb3_reference_return']:>+13.3f}")
        if len(t["ours_vs_brax_rounds"]) > 1:
            lines.append("  ours / brax by round: " + ", ".join(f"{x:.2f}x" for x in t["ours_vs_brax_rounds"])
                         + " (steps/s above: medians)")
        lines.append(f"  ours / brax SPS: {t['ours_vs_brax_sps']:.2f}x; ours / sb3 SPS: "
                     f"{cell(t['ours_vs_sb3_sps'], '.1f')}x; sb3 on the jax env / on the reference: "
                     f"{cell(t['sb3_jax_vs_reference_sps'], '.1f')}x")
    lines.append(f"ours: {r['ours_gflops']:.1f} GFLOP/s in dense layers = {100 * r['ours_peak_fraction']:.1f}% of the "
                 f"measured f32 matmul peak ({r['matmul_peak_gflops']:.1f} GFLOP/s)")
    return "\n".join(lines)
