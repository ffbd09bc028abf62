"""`jaxphase bench ppo`: our PPO, Brax's PPO and (if installed) Stable-Baselines3's PPO, side by side.

Same env (PyFlags against the red rule player), same budget, same network (separate actor and critic
MLPs, tanh), same batch (num_envs x unroll_length per update, split in num_minibatches, update_epochs
passes). Ours and Brax's run the JAX simulator; SB3 runs the reference gymnasium env in a DummyVecEnv
(which is what an SB3 user has). Also measures the machine's f32 matmul peak in the same process and the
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

from jaxphase.config import config_from_dict
from jaxphase.ppo.train import make_train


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


def _ours(steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int, unroll: int, minibatches: int,
          epochs: int, say: Callable) -> dict:
    cfg = config_from_dict({
        "env": {"name": "pyflags", "horizon": horizon},
        "network": {"hidden": list(hidden), "shared": False},
        "ppo": {"total_steps": steps, "num_envs": num_envs, "unroll_length": unroll, "num_minibatches": minibatches,
                "update_epochs": epochs, "ent_coef": 0.01},
        "run": {"chunk_iterations": 10},
    })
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

    ret = evaluate_policy(trainer, (state.params, state.obs_stats), episodes=16, seed=1).mean_return
    say(f"  ours:  {sps:,.0f} steps/s, final return {ret:+.3f} (deterministic, 16 episodes; compile {compile_s:.1f} s)")
    return {"sps": sps, "return": ret, "compile_s": compile_s}


def _brax(steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int, unroll: int, minibatches: int,
          epochs: int, say: Callable) -> dict:
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import train as brax_ppo

    from envs.pyflags import PyFlags, PyFlagsConfig
    from jaxphase.compat import install_brax_shims

    install_brax_shims()
    seqs = num_envs  # sequences of `unroll` steps per update, as ours
    log = []
    make = functools.partial(ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=hidden,
                             value_hidden_layer_sizes=hidden)
    brax_ppo.train(
        environment=PyFlags(PyFlagsConfig(horizon=horizon)), num_timesteps=steps, episode_length=horizon,
        num_envs=num_envs, unroll_length=unroll, batch_size=seqs // minibatches, num_minibatches=minibatches,
        num_updates_per_batch=epochs, entropy_cost=0.01, discounting=0.99, gae_lambda=0.95, learning_rate=3e-4,
        clipping_epsilon=0.2, normalize_observations=True, network_factory=make, num_evals=4, num_eval_envs=16,
        seed=0, progress_fn=lambda step, metrics: log.append(dict(metrics)),
    )
    trained = [m for m in log if "training/sps" in m]
    sps = float(trained[-1]["training/sps"]) if trained else math.nan  # the last epoch: compile excluded
    ret = float(log[-1]["eval/episode_reward"])
    say(f"  brax:  {sps:,.0f} steps/s, final return {ret:+.3f} (its deterministic eval, 16 episodes)")
    return {"sps": sps, "return": ret}


def _sb3(steps: int, horizon: int, hidden: tuple[int, ...], num_envs: int, unroll: int, minibatches: int,
         epochs: int, say: Callable) -> dict | None:
    try:
        import torch
        from stable_baselines3 import PPO
        from stable_baselines3.common.env_util import make_vec_env
    except ImportError:
        say("  sb3:   not installed (pip install -e '.[bench]'), skipped")
        return None
    from envs.pyflags import PyFlagsConfig
    from envs.pyflags.reference import ReferencePyFlags

    torch.set_num_threads(2)
    venv = make_vec_env(lambda: ReferencePyFlags(PyFlagsConfig(horizon=horizon)), n_envs=num_envs, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=unroll, batch_size=num_envs * unroll // minibatches, n_epochs=epochs,
                ent_coef=0.01, learning_rate=3e-4, gamma=0.99, gae_lambda=0.95, clip_range=0.2, seed=0, verbose=0,
                policy_kwargs={"net_arch": {"pi": list(hidden), "vf": list(hidden)}, "activation_fn": torch.nn.Tanh})
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    sps = steps / (time.perf_counter() - t)
    infos = [e["r"] for e in model.ep_info_buffer]
    ret = float(np.mean(infos[-num_envs:])) if infos else math.nan
    say(f"  sb3:   {sps:,.0f} steps/s, final return {ret:+.3f}")
    return {"sps": sps, "return": ret}


def bench_ppo(steps: int = 204_800, sb3_steps: int | None = None, horizon: int = 512, hidden=(64, 64),
              num_envs: int = 32, unroll: int = 64, minibatches: int = 4, epochs: int = 4,
              progress: Callable[[str], None] | None = print) -> dict:
    say = progress or (lambda _m: None)
    args = (horizon, tuple(hidden), num_envs, unroll, minibatches, epochs, say)
    say(f"PPO on PyFlags vs the rule player: {steps:,} steps, network {tuple(hidden)} tanh (actor and critic), "
        f"batch {num_envs} x {unroll}, {minibatches} minibatches x {epochs} epochs")
    peak = matmul_peak()
    say(f"  f32 matmul peak (2048^3, jit): {peak / 1e9:,.1f} GFLOP/s")
    ours = _ours(steps, *args)
    brax = _brax(steps, *args)
    sb3 = _sb3(sb3_steps or steps, *args)
    flops = _flops_per_env_step(136, tuple(hidden), 3, epochs) * ours["sps"]
    result = {
        "ours_sps": ours["sps"], "brax_sps": brax["sps"], "sb3_sps": sb3["sps"] if sb3 else None,
        "ours_return": ours["return"], "brax_return": brax["return"], "sb3_return": sb3["return"] if sb3 else None,
        "ours_vs_brax_sps": ours["sps"] / brax["sps"],
        "ours_vs_sb3_sps": ours["sps"] / sb3["sps"] if sb3 else None,
        "matmul_peak_gflops": peak / 1e9, "ours_gflops": flops / 1e9, "ours_peak_fraction": flops / peak,
        "steps": steps, "sb3_steps": sb3_steps or steps, "ours_compile_s": ours["compile_s"],
    }
    return result


def format_table(r: dict) -> str:
    def cell(x, fmt):
        return "-" if x is None else format(x, fmt)

    lines = [f"{'':8} {'steps/s':>12} {'final return':>13}",
             f"{'ours':8} {r['ours_sps']:>12,.0f} {r['ours_return']:>+13.3f}",
             f"{'brax':8} {r['brax_sps']:>12,.0f} {r['brax_return']:>+13.3f}",
             f"{'sb3':8} {cell(r['sb3_sps'], '>12,.0f')} {cell(r['sb3_return'], '>+13.3f')}",
             f"ours / brax SPS: {r['ours_vs_brax_sps']:.2f}x; ours / sb3 SPS: {cell(r['ours_vs_sb3_sps'], '.1f')}x",
             f"ours: {r['ours_gflops']:.1f} GFLOP/s in dense layers = {100 * r['ours_peak_fraction']:.1f}% of the "
             f"measured f32 matmul peak ({r['matmul_peak_gflops']:.1f} GFLOP/s)"]
    return "\n".join(lines)
