"""`jaxphase bench offpolicy`: our DDPG + HER against Stable-Baselines3's DDPG + `HerReplayBuffer`, side by side.

The same algorithm on both sides, without demonstrations: DDPG with HER's "future" relabelling (k = 4: a
sampled transition keeps its goal with probability 1/5), actor and critic 3 x 256 ReLU (the actor tanh out),
batch 256, Adam 1e-3 for both, gamma 0.98, Polyak 0.95 (SB3: tau = 0.05), Gaussian exploration noise of std
0.1 clipped to [-1, 1] (ours: `noise_eps` 0.1 and `random_eps` 0.0, as SB3's `NormalActionNoise`; no uniform
random actions), 2 envs x 50 steps (2 whole episodes) then 40 gradient steps per cycle, 1M-transition
replay, observations not normalised and the TD target not clipped (SB3 does neither), 1 seed.

- ours: `jaxphase.offpolicy` (`method: her_demos` with `her.demo_batch_size` 0, `rl_coef` 1, `bc_coef` 0: no
  demonstration samples and no BC term; `her.demo_episodes` 1, the minimum, is played once at setup and never
  read) on our JAX FetchPickAndPlace (`reward_form: gymnasium`: -1/0 rewards as gymnasium's; backend auto,
  which is MuJoCo C on a CPU).
- SB3: `DDPG("MultiInputPolicy", ..., replay_buffer_class=HerReplayBuffer)` on gymnasium-robotics'
  `FetchPickAndPlace-v4` in a `DummyVecEnv` of 2 envs with `train_freq=(50, "step")`, `gradient_steps=40`:
  2 x 50 = 100 transitions per 40 updates, our cycle. (One env with `train_freq=(2, "episode")` gives the
  same 100 : 40; SB3 allows episode units with one env only, and 2 envs mirror our 2 parallel episodes.)
  `learning_starts=0`: SB3's default of 100 would act uniformly at random for the first 100 steps and skip
  the first cycle's updates; with 0 it acts with policy + noise from the start and first trains after 100
  steps, as ours. `torch.set_num_threads(2)`.

What still differs, by design of the two libraries: ours adds HER's action L2 penalty (`action_l2` 1.0 x the
mean squared action to the actor's loss; SB3's DDPG has none), and ours moves the target networks once per
cycle (HER's DDPG: 0.95 target + 0.05 online after the 40 updates) where SB3 moves them after every gradient
step with tau 0.05 (40 times per cycle, so its targets track the online nets faster). Neither changes the
FLOPs of a gradient step; SB3's per-step target update costs it about 0.4 ms of its 15-22 ms step
(docs/benchmarks.md).

Figures: steps/s (ours: the chunks after the first, so compile is excluded and reported apart; SB3: steps /
wall time of `learn()`); success at equal env steps (each trainer's final deterministic policy over the same
number of evaluation episodes of its own env, gymnasium's `is_success` at the episode's last step; and the
training episodes' success over the last 20 episodes, ours `episode_success`, SB3's `ep_success_buffer`);
and where the time goes: ours per gradient step (from a second run of ours with 1 update per cycle) and per
rollout, SB3 per gradient step (40 of `model.train` timed after training) and per rollout, against the f32
matmul peak of each library on this machine.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Callable

from jaxphase.bench.sb3_logging import without_log_folder

HORIZON = 50
NUM_ENVS = 2
UPDATES = 40
CYCLE = NUM_ENVS * HORIZON  # env steps per cycle (= per iteration of ours)
HIDDEN = (256, 256, 256)
BATCH = 256
EVAL_EPISODES = 20
TRAIN_WINDOW = 20  # training episodes the training-time success is averaged over
OBS, GOAL, ACTION = 25, 3, 4  # Fetch's observation, goal and action sizes (the flat obs: 25 + 2 x 3 = 31)


def check_steps(steps: int) -> str | None:
    """Why `steps` is not a valid budget, or None."""
    if steps < 2 * CYCLE or steps % CYCLE:
        return (f"must be a multiple of {CYCLE} (one cycle: {NUM_ENVS} episodes x {HORIZON} steps) and at least "
                f"{2 * CYCLE} (a first chunk to compile, then timed ones), got {steps}")
    return None


def steps_arg(text: str) -> int:
    """argparse type of `--steps`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer {text!r}") from None
    problem = check_steps(value)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return value


def chunk_iterations(iterations: int) -> int:
    """Iterations per jitted chunk: the largest of 10, 5, 2, 1 that divides `iterations` into >= 2 chunks."""
    return next(c for c in (10, 5, 2, 1) if iterations % c == 0 and iterations // c >= 2)


def ours_config(steps: int, updates: int = UPDATES):
    """Our trainer's config for the comparison (the module docstring lists each value's SB3 counterpart)."""
    from jaxphase.config import config_from_dict

    iterations = steps // CYCLE
    return config_from_dict({
        "method": "her_demos",
        "env": {"name": "fetch-pick-and-place", "horizon": HORIZON, "backend": "auto", "reward_form": "gymnasium"},
        "offpolicy": {"total_steps": steps, "num_envs": NUM_ENVS, "updates": updates, "batch_size": BATCH,
                      "buffer_size": 1_000_000, "gamma": 0.98, "polyak": 0.95, "actor_learning_rate": 1e-3,
                      "critic_learning_rate": 1e-3, "hidden": list(HIDDEN), "activation": "relu", "action_l2": 1.0,
                      "noise_eps": 0.1, "random_eps": 0.0, "clip_return": False, "normalize_observations": False},
        "her": {"relabel": "future", "k": 4, "demo_episodes": 1, "demo_batch_size": 0, "rl_coef": 1.0,
                "bc_coef": 0.0},
        "run": {"seed": 0, "seeds": 1, "chunk_iterations": chunk_iterations(iterations)},
    })


def flops_per_update(hidden: tuple[int, ...] = HIDDEN, batch: int = BATCH) -> float:
    """Dense-layer FLOPs of one DDPG gradient step (both libraries do the same): the target actor and target
    critic forward on s'; the critic forward + backward (~3 forwards); the actor forward, the critic forward
    on pi(s), the backward through the critic to the action (~1 forward) and through the actor (~2)."""
    obs = OBS + 2 * GOAL

    def tower(inp: int, out: int) -> float:
        widths = (inp, *hidden, out)
        return sum(2 * a * b for a, b in zip(widths[:-1], widths[1:]))

    actor, critic = tower(obs, ACTION), tower(obs + ACTION, 1)
    return batch * ((actor + critic) + 3 * critic + (3 * actor + 2 * critic))


def torch_matmul_peak(n: int = 2048, repeats: int = 5) -> float:
    """Median f32 FLOP/s of an n x n matmul in torch (its thread setting as set)."""
    import torch

    a = torch.randn(n, n)
    a @ a
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        a @ a
        times.append(time.perf_counter() - t)
    return 2 * n**3 / statistics.median(times)


def _ours_success(trainer, state, episodes: int, seed: int) -> float:
    """Final-step success of the deterministic actor over `episodes` episodes of our env (one vmapped batch)."""
    import jax
    import jax.numpy as jnp

    env = trainer.env

    def episode(key):
        def body(s, _):
            nxt = env.step(s, trainer.act(state, s.obs))
            return nxt, nxt.metrics["step_success"]

        _, success = jax.lax.scan(body, env.reset(key), None, length=env.horizon)
        return success[-1]

    keys = jax.random.split(jax.random.PRNGKey(seed), episodes)
    return float(jnp.mean(jax.jit(jax.vmap(episode))(keys)))


def _run_ours(steps: int, updates: int) -> dict:
    """Train ours for `steps` env steps: setup, compile, first chunk, then timed chunks. Returns the timings,
    the final state, the trainer and the training episodes' success per iteration."""
    import jax
    import numpy as np

    from jaxphase.offpolicy.train import make_train

    cfg = ours_config(steps, updates)
    t = time.perf_counter()
    trainer = make_train(cfg)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    jax.block_until_ready(state)
    setup_s = time.perf_counter() - t
    t = time.perf_counter()
    chunk = jax.jit(trainer.chunk).lower(state).compile()
    compile_s = time.perf_counter() - t
    t = time.perf_counter()
    state, m = chunk(state)
    jax.block_until_ready(m)
    first_s = time.perf_counter() - t
    successes = [np.asarray(m["episode_success"])]
    chunks = cfg.iterations // cfg.run.chunk_iterations - 1
    t = time.perf_counter()
    for _ in range(chunks):
        state, m = chunk(state)
        successes.append(m["episode_success"])
    jax.block_until_ready(state)
    timed_s = time.perf_counter() - t
    timed_iterations = chunks * cfg.run.chunk_iterations
    return {"trainer": trainer, "state": state, "setup_s": setup_s, "compile_s": compile_s, "first_chunk_s": first_s,
            "sps": timed_iterations * CYCLE / timed_s, "iteration_s": timed_s / timed_iterations,
            "timed_steps": timed_iterations * CYCLE,
            "train_success": np.concatenate([np.asarray(s) for s in successes]),
            "env_steps": int(state.env_steps)}


def _ours(steps: int, profile: bool, say: Callable) -> dict:
    r = _run_ours(steps, UPDATES)
    success = _ours_success(r["trainer"], r["state"], EVAL_EPISODES, seed=1)
    train_success = float(r["train_success"][-(TRAIN_WINDOW // NUM_ENVS):].mean())
    out = {"sps": r["sps"], "compile_s": r["compile_s"], "setup_s": r["setup_s"], "first_chunk_s": r["first_chunk_s"],
           "timed_steps": r["timed_steps"], "env_steps": r["env_steps"], "eval_success": success,
           "train_success": train_success, "iteration_s": r["iteration_s"]}
    say(f"  ours: {r['sps']:,.0f} steps/s over {r['timed_steps']:,} steps after the first chunk (compile "
        f"{r['compile_s']:.1f} s, setup {r['setup_s']:.1f} s); eval success {success:.2f} ({EVAL_EPISODES} "
        f"episodes), training {train_success:.2f} (last {TRAIN_WINDOW} episodes)")
    del r
    if profile:
        # The same trainer with 1 gradient step per cycle: its iteration is the rollout (+ one update), and
        # the difference to 40 updates gives the time of one.
        p = _run_ours(20 * CYCLE, 1)
        per_update = max(0.0, (out["iteration_s"] - p["iteration_s"]) / (UPDATES - 1))
        rollout = max(p["iteration_s"] - per_update, 1e-9)
        out.update({"updates1_sps": p["sps"], "update_ms": 1e3 * per_update, "rollout_ms": 1e3 * rollout,
                    "rollout_sps": CYCLE / rollout})
        say(f"  ours with 1 update per cycle: {p['sps']:,.0f} steps/s; one gradient step {1e3 * per_update:.2f} ms, "
            f"rollout of {CYCLE} steps {1e3 * rollout:.0f} ms ({CYCLE / rollout:,.0f} steps/s)")
    return out


def _sb3_success(model, episodes: int, seed: int) -> float:
    """Final-step `is_success` of SB3's deterministic policy over `episodes` episodes of FetchPickAndPlace-v4."""
    import gymnasium

    env = gymnasium.make("FetchPickAndPlace-v4")
    wins = []
    for i in range(episodes):
        obs, info = env.reset(seed=seed * 100_000 + i)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        wins.append(float(info["is_success"]))
    env.close()
    return sum(wins) / len(wins)


def _sb3(steps: int, profile: bool, say: Callable) -> dict | None:
    try:
        import gymnasium
        import gymnasium_robotics
        import numpy as np
        import torch
        from stable_baselines3 import DDPG, HerReplayBuffer
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError as err:
        say(f"  sb3: not installed ({err.name}; pip install -e '.[dev]'), skipped")
        return None
    gymnasium.register_envs(gymnasium_robotics)
    torch.set_num_threads(2)
    venv = make_vec_env("FetchPickAndPlace-v4", n_envs=NUM_ENVS, seed=0)
    model = DDPG("MultiInputPolicy", venv, replay_buffer_class=HerReplayBuffer,
                 replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
                 learning_rate=1e-3, buffer_size=1_000_000, learning_starts=0, batch_size=BATCH, tau=0.05,
                 gamma=0.98, train_freq=(HORIZON, "step"), gradient_steps=UPDATES,
                 action_noise=NormalActionNoise(np.zeros(ACTION), 0.1 * np.ones(ACTION)),
                 policy_kwargs=dict(net_arch=list(HIDDEN)), seed=0, verbose=0)
    without_log_folder(model)
    peak = torch_matmul_peak() if profile else None  # on the threads SB3 trains with, just before it does
    t = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t
    sps = steps / wall
    recent = list(model.ep_success_buffer)[-TRAIN_WINDOW:]
    train_success = float(np.mean(recent)) if recent else float("nan")
    success = _sb3_success(model, EVAL_EPISODES, seed=1)
    out = {"sps": sps, "learn_s": wall, "updates": int(model._n_updates), "eval_success": success,
           "train_success": train_success, "cycle_s": wall / (steps // CYCLE),
           "torch_matmul_peak_gflops": None if peak is None else peak / 1e9}
    say(f"  sb3:  {sps:,.0f} steps/s ({steps:,} steps, {out['updates']:,} gradient steps, learn() {wall:.1f} s); eval "
        f"success {success:.2f} ({EVAL_EPISODES} episodes), training {train_success:.2f} (last {len(recent)} episodes)")
    if profile:
        times = []
        for _ in range(3):  # after the evaluation: these extra updates change nothing reported above
            t = time.perf_counter()
            model.train(gradient_steps=UPDATES, batch_size=BATCH)
            times.append(time.perf_counter() - t)
        per_update = statistics.median(times) / UPDATES
        t = time.perf_counter()
        for _ in range(UPDATES):  # the HerReplayBuffer's share of a gradient step: sampling + relabelling
            model.replay_buffer.sample(BATCH, env=model._vec_normalize_env)
        sample = (time.perf_counter() - t) / UPDATES
        rollout = max(out["cycle_s"] - UPDATES * per_update, 1e-9)
        out.update({"update_ms": 1e3 * per_update, "sample_ms": 1e3 * sample, "rollout_ms": 1e3 * rollout,
                    "rollout_sps": CYCLE / rollout})
        say(f"  sb3 profile: one gradient step {1e3 * per_update:.2f} ms, of which HER sampling {1e3 * sample:.2f} ms; "
            f"rest of a cycle (rollout of {CYCLE} steps, buffer writes) {1e3 * rollout:.0f} ms "
            f"({CYCLE / rollout:,.0f} steps/s)")
    return out


def bench_offpolicy(steps: int = 10_000, profile: bool = True, progress: Callable[[str], None] | None = print) -> dict:
    """Ours and SB3's DDPG + HER on FetchPickAndPlace for `steps` env steps each; see the module docstring."""
    problem = check_steps(steps)
    if problem:
        raise ValueError(f"steps: {problem}")
    import envs.fetch  # noqa: F401  (before any JAX computation: the XLA flag MuJoCo/MJX need on CPU)
    from jaxphase.bench.ppo import matmul_peak

    say = progress or (lambda _m: None)
    say(f"DDPG + HER (future, k=4) on FetchPickAndPlace, {steps:,} env steps each, {NUM_ENVS} envs x {HORIZON} "
        f"steps then {UPDATES} gradient steps per cycle, {HIDDEN} ReLU, batch {BATCH}, 1 seed")
    result: dict = {"steps": steps, "eval_episodes": EVAL_EPISODES, "flops_per_update": flops_per_update()}
    if profile:
        result["jax_matmul_peak_gflops"] = matmul_peak() / 1e9  # just before ours trains
    result["ours"] = _ours(steps, profile, say)
    sb3 = _sb3(steps, profile, say)
    result["sb3"] = sb3
    peak = sb3.pop("torch_matmul_peak_gflops") if sb3 else None
    if peak is not None:
        result["torch_matmul_peak_gflops"] = peak
    ours = result["ours"]
    result["ours_vs_sb3_sps"] = ours["sps"] / sb3["sps"] if sb3 else None
    if profile:
        for name, peak_key in (("ours", "jax_matmul_peak_gflops"), ("sb3", "torch_matmul_peak_gflops")):
            r = result[name]
            if r is not None and "update_ms" in r and peak_key in result:
                r["update_gflops"] = result["flops_per_update"] / (r["update_ms"] * 1e-3) / 1e9
                r["update_peak_fraction"] = r["update_gflops"] / result[peak_key]
    return result


def format_table(r: dict) -> str:
    """The result of `bench_offpolicy` as a table, the ratio and (if measured) where the time goes."""
    def cell(x, fmt):
        return "-" if x is None or x != x else format(x, fmt)

    ours, sb3 = r["ours"], r.get("sb3") or {}
    lines = [f"DDPG + HER on FetchPickAndPlace, {r['steps']:,} env steps each; success: final-step is_success, "
             f"final deterministic policy over {r['eval_episodes']} episodes (eval) and the last {TRAIN_WINDOW} "
             "training episodes (train)",
             f"  {'':6} {'steps/s':>9} {'eval success':>13} {'train success':>14} {'ms / update':>12} "
             f"{'rollout ms / 100 steps':>23}",
             f"  {'ours':6} {ours['sps']:>9,.0f} {ours['eval_success']:>13.2f} {ours['train_success']:>14.2f} "
             f"{cell(ours.get('update_ms'), '>12.2f')} {cell(ours.get('rollout_ms'), '>23.0f')}",
             f"  {'sb3':6} {cell(sb3.get('sps'), '>9,.0f')} {cell(sb3.get('eval_success'), '>13.2f')} "
             f"{cell(sb3.get('train_success'), '>14.2f')} {cell(sb3.get('update_ms'), '>12.2f')} "
             f"{cell(sb3.get('rollout_ms'), '>23.0f')}",
             f"  ours / sb3 SPS: {cell(r.get('ours_vs_sb3_sps'), '.2f')}x (target >= 3x); ours compile "
             f"{ours['compile_s']:.1f} s (excluded), setup {ours['setup_s']:.1f} s"]
    if "update_gflops" in ours:
        lines.append(f"  ours: a gradient step = {r['flops_per_update'] / 1e6:,.0f} MFLOP of dense layers, "
                     f"{ours['update_gflops']:.0f} GFLOP/s = {100 * ours['update_peak_fraction']:.0f}% of JAX's "
                     f"f32 matmul peak ({r['jax_matmul_peak_gflops']:.0f} GFLOP/s); with 1 update per cycle "
                     f"{ours['updates1_sps']:,.0f} steps/s")
    if "update_gflops" in sb3:
        sampling = (f"; HER sampling {sb3['sample_ms']:.2f} ms of its {sb3['update_ms']:.2f} ms"
                    if "sample_ms" in sb3 else "")
        lines.append(f"  sb3:  {sb3['update_gflops']:.0f} GFLOP/s per gradient step = "
                     f"{100 * sb3['update_peak_fraction']:.0f}% of torch's f32 matmul peak "
                     f"({r['torch_matmul_peak_gflops']:.0f} GFLOP/s){sampling}")
    return "\n".join(lines)
