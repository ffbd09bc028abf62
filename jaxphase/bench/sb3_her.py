"""`jaxphase bench sb3-her`: Stable-Baselines3's DDPG + `HerReplayBuffer` on our FetchPickAndPlace (the gymnasium
id `jaxphase/fetch-pick-and-place-v0`, MuJoCo C backend, gymnasium-robotics' goal-env interface) against the same
learner on gymnasium-robotics' `FetchPickAndPlace-v4`, side by side in one run.

The same SB3 settings on both sides (HER "future", k = 4; batch 256; a (256, 256, 256) MultiInputPolicy;
learning_starts 1000, one gradient step per env step), one seed, `--steps` env steps each. The figure is SB3's
env steps per second, learning included: what a user of SB3 sees when swapping the env. Ours steps one jitted
env per call (no batching: SB3 steps one env), so the ratio measures the env call and SB3's HER bookkeeping
on our Dict observations, not our vectorised throughput (`jaxphase bench env fetch-pick-and-place` measures that).
"""

from __future__ import annotations

import contextlib
import io
import time
from typing import Callable

from jaxphase.bench.sb3_logging import without_log_folder

SETTINGS = {"batch_size": 256, "learning_starts": 1000, "train_freq": 1, "gradient_steps": 1, "seed": 0,
            "policy_kwargs": {"net_arch": [256, 256, 256]}, "buffer_size": 1_000_000,
            "replay_buffer_kwargs": {"n_sampled_goal": 4, "goal_selection_strategy": "future"}}


def _ours():
    import gymnasium as gym

    import envs  # noqa: F401  (registers the ids)

    return gym.make("jaxphase/fetch-pick-and-place-v0", backend="mujoco")


def _gymnasium_robotics():
    import gymnasium as gym

    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        import gymnasium_robotics  # prints a notice about the Adroit envs on import
    gym.register_envs(gymnasium_robotics)
    return gym.make("FetchPickAndPlace-v4")


def steps_per_second(make_env: Callable, steps: int) -> dict:
    """SB3 DDPG + HER for `steps` env steps on `make_env()`: steps/s (learning included) and the success
    rate of its last 20 training episodes."""
    import numpy as np
    from stable_baselines3 import DDPG, HerReplayBuffer

    env = make_env()
    model = without_log_folder(DDPG("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer, verbose=0, **SETTINGS))
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - t0
    success = list(model.ep_success_buffer)[-20:]
    env.close()
    return {"steps": steps, "wall_s": round(wall, 2), "steps_per_s": steps / wall,
            "train_success_last_20": float(np.mean(success)) if success else None}


def bench_sb3_her(steps: int = 3000, progress: Callable | None = print) -> dict:
    say = progress or (lambda *_: None)
    say(f"SB3 DDPG + HER, {steps} steps on jaxphase/fetch-pick-and-place-v0 (ours, MuJoCo C)")
    ours = steps_per_second(_ours, steps)
    say(f"SB3 DDPG + HER, {steps} steps on FetchPickAndPlace-v4 (gymnasium-robotics)")
    theirs = steps_per_second(_gymnasium_robotics, steps)
    return {"steps": steps, "ours": ours, "gymnasium_robotics": theirs,
            "ratio": ours["steps_per_s"] / theirs["steps_per_s"], "settings": SETTINGS}


def format_table(result: dict) -> str:
    rows = [("jaxphase/fetch-pick-and-place-v0", result["ours"]), ("FetchPickAndPlace-v4", result["gymnasium_robotics"])]
    lines = [f"{'env':<32} {'steps':>7} {'wall s':>8} {'steps/s':>9}"]
    lines += [f"{name:<32} {r['steps']:>7} {r['wall_s']:>8.1f} {r['steps_per_s']:>9.1f}" for name, r in rows]
    lines.append(f"ratio ours / gymnasium-robotics: {result['ratio']:.2f}x (SB3's learner included on both sides)")
    return "\n".join(lines)
