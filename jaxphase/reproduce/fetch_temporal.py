"""`jaxphase reproduce fetch-temporal`: temporal phasing on Fetch, a cell of the matrix the paper left empty
(it phases Fetch by reward only).

Trains TP V1 from scratch (`configs/fetch_<task>/temporal_cpu.yaml`: our default TP's options, the per-step
noisy rule player sharing control) and PPO from scratch on the sparse reward (`ppo_cpu.yaml`), the same seeds
and env steps, through the same driver as `jaxphase train` (logs, checkpoints, `--resume`). Then each seed's
policy alone plays on the training protocol (actions sampled as in training, and the mean action), and the
noisy demonstrator and the clean rule play on the same protocol. Writes
`docs/results/fetch-temporal-<task>.json` (`--results` elsewhere; `-smoke` at smoke scale) with, per row,
`policy_step_success` (+ `_se`, per seed, with the mean action too), `seeds_at_beta_1`, `final_beta_per_seed`,
`mean_training_success`; at the top `demonstrator_return` (+ `_se`: the noisy player's episode score, steps at
the goal per episode), `demonstrator_step_success` and `rule_step_success`.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from jaxphase.config import ConfigError, load_config
from jaxphase.logs import read_metrics
from jaxphase.reproduce.fetch_reward import mean_training_success, policy_step_success, step_curves
from jaxphase.reproduce.pyflags_temporal import Reproduction, _cores

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
TASKS = ("pick-and-place", "slide")
SCALES = ("cpu", "smoke")
ROWS = {"TP V1": "temporal_cpu", "PPO": "ppo_cpu"}
SMOKE = ["network.hidden=[16, 16]", "ppo.num_envs=4", "ppo.unroll_length=16", "ppo.num_minibatches=2",
         "ppo.update_epochs=1", "ppo.total_steps=192", "run.chunk_iterations=3", "run.checkpoint_every=1",
         "run.eval_episodes=1", "temporal.window=2"]


def row_config(task: str, row: str, scale: str, seeds: int, steps: int | None):
    overrides = [f"run.seeds={seeds}"] + (SMOKE if scale == "smoke" else [])
    if steps is not None:
        overrides.append(f"ppo.total_steps={steps}")
    return load_config(CONFIGS / f"fetch_{task.replace('-', '_')}" / f"{ROWS[row]}.yaml", overrides)


def reproduce_fetch_temporal(task: str = "pick-and-place", scale: str = "cpu", seeds: int = 2,
                             out: str | Path | None = None, results: str | Path | None = None, resume: bool = False,
                             eval_episodes: int | None = None, show_progress: bool = True,
                             steps: int | None = None) -> Reproduction:
    from jaxphase.driver import run_training
    from jaxphase.evaluate import demonstrator_score, rule_score

    if task not in TASKS:
        raise ConfigError(f"--env {task!r}: allowed {', '.join(TASKS)}")
    if scale not in SCALES:
        raise ConfigError(f"--scale {scale!r}: fetch-temporal allows {', '.join(SCALES)}")
    say = print if show_progress else (lambda *a, **k: None)
    out = Path(out or f"runs/reproduce-fetch-temporal-{task}-{scale}")
    results = Path(results) if results else out
    episodes = eval_episodes or (4 if scale == "smoke" else 256)
    t0 = time.perf_counter()
    rows = {}
    for i, (row, stem) in enumerate(ROWS.items()):
        cfg = row_config(task, row, scale, seeds, steps)
        run = out / stem
        say(f"[{i + 1}/{len(ROWS)}] {row}: {stem}.yaml, {cfg.ppo.total_steps:,} steps x {seeds} seeds -> {run}")
        if not (resume and (run / "summary.json").is_file()):
            run_training(cfg, run, resume=resume and run.exists(), show_progress=show_progress)
        curves = step_curves(read_metrics(run / "metrics.csv"))
        sampled = policy_step_success(run, episodes)
        mean_action = policy_step_success(run, episodes, sample=False)
        final_beta = [float(c["beta"][-1]) for c in curves]
        spread = float(np.std(sampled, ddof=1) / math.sqrt(len(sampled))) if len(sampled) > 1 else 0.0
        rows[row] = {"preset": f"configs/fetch_{task.replace('-', '_')}/{stem}.yaml",
                     "policy_step_success": float(np.mean(sampled)), "policy_step_success_se": spread,
                     "policy_step_success_per_seed": sampled, "policy_step_success_mean_action": mean_action,
                     "seeds_at_beta_1": int(sum(b >= 1.0 for b in final_beta)), "final_beta_per_seed": final_beta,
                     "mean_training_success": float(np.mean(mean_training_success(curves))),
                     "mean_training_success_per_seed": mean_training_success(curves)}
        r = rows[row]
        say(f"    policy alone: per-step success {r['policy_step_success']:.3f} (seeds "
            f"{', '.join(f'{x:.3f}' for x in sampled)}), seeds at beta 1: {r['seeds_at_beta_1']}/{seeds}")
    cfg = row_config(task, "TP V1", scale, seeds, steps)
    horizon = cfg.env_horizon
    demo, demo_se = demonstrator_score(cfg, 16 * episodes)
    rule, rule_se = rule_score(cfg, 16 * episodes)
    summary = {
        "command": f"jaxphase reproduce fetch-temporal --env {task} --scale {scale} --seeds {seeds}"
                   + (f" --steps {steps}" if steps else ""),
        "env": f"fetch-{task}", "scale": scale, "seeds": seeds, "horizon": horizon,
        "demonstrator_return": demo, "demonstrator_return_se": demo_se,
        "demonstrator_step_success": demo / horizon, "rule_step_success": rule / horizon,
        "rule_step_success_se": rule_se / horizon, "rows": rows, "wall_s": round(time.perf_counter() - t0, 1),
        "machine": f"{_cores()} cores",
        "definitions": {
            "demonstrator_return": "the noisy demonstrator's episode score (steps at the goal per episode, of the "
                                   "horizon) over 16 x eval episodes: the player TP mixes with",
            "policy_step_success": "mean over seeds of each seed's policy alone (actions sampled as in training) "
                                   "over eval episodes; _se: the seeds' standard error",
            "seeds_at_beta_1": "seeds whose beta ended at 1 (PPO counts as 1: no phasing)",
        },
    }
    results.mkdir(parents=True, exist_ok=True)
    path = results / (f"fetch-temporal-{task}" + ("-smoke" if scale == "smoke" else "") + ".json")
    path.write_text(json.dumps(summary, indent=1))
    return Reproduction(summary, None, path)


def format_summary(summary: dict) -> str:
    lines = [f"{'row':<8} {'policy alone':>13} {'per seed':>20} {'beta 1':>7} {'mean train':>11}"]
    for name, r in summary["rows"].items():
        seeds = ", ".join(f"{x:.3f}" for x in r["policy_step_success_per_seed"])
        lines.append(f"{name:<8} {r['policy_step_success']:>13.3f} {seeds:>20} {r['seeds_at_beta_1']:>7} "
                     f"{r['mean_training_success']:>11.3f}")
    lines.append(f"noisy demonstrator: per-step success {summary['demonstrator_step_success']:.3f}; clean rule "
                 f"{summary['rule_step_success']:.3f}")
    return "\n".join(lines)
