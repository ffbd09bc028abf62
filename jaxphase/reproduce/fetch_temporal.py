"""`jaxphase reproduce fetch-temporal`: temporal phasing on Fetch, a cell of the matrix the paper left empty
(it phases Fetch by reward only).

Trains, the same seeds and env steps for every row, grouped by what they assume of the demonstrator: TP V1
from scratch (`configs/fetch-<task>/temporal_cpu.yaml`: our default TP's options, the per-step noisy rule player
sharing control, BC toward the rule's action on every step: a queryable rule); PPO + BC (`ppo_bc_cpu.yaml`: the
same imitation term with beta 1 from the first step, the row that isolates the curriculum); TP act-only
(`temporal_act_only_cpu.yaml`: BC only on the demonstrator's own steps, toward the action it played: the paper's
assumption); PPO from scratch on the sparse reward (`ppo_cpu.yaml`: none). All through the same driver as
`jaxphase train` (logs, checkpoints, `--resume`). Then each seed's policy alone plays on the training protocol
(actions sampled as in training, and the mean action), and the noisy demonstrator and the clean rule play on the
same protocol. Writes `fetch-temporal-<task>.json` (`-smoke` at smoke scale; the committed ones are in docs/results)
into `--results` (default `--out`, under runs/; a committed file is refused before training without `--force`)
with, per row, `assumes`, `policy_step_success` (+ `_se`, per seed, with the mean action too),
`seeds_at_beta_1`, `final_beta_per_seed`, `mean_training_success` (+ `_se`, per seed); `curriculum_effect`: TP
V1 minus PPO + BC on both scores, with the standard error of the difference; at the top `demonstrator_return`
(+ `_se`: the noisy player's episode score, steps at the goal per episode), `demonstrator_step_success` and
`rule_step_success`.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from jaxphase.config import ConfigError, load_config
from jaxphase.logs import read_metrics
from jaxphase.reproduce.fetch_reward import fetch_task, mean_training_success, policy_step_success, step_curves
from jaxphase.reproduce.outputs import output_dirs, refuse_overwrite
from jaxphase.reproduce.pyflags_temporal import Reproduction, cpu_cores, assumes

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
SCALES = ("cpu", "smoke")
ROWS = {"TP V1": "temporal_cpu", "PPO + BC": "ppo_bc_cpu", "TP act-only": "temporal_act_only_cpu",
        "PPO": "ppo_cpu"}
SMOKE = ["network.hidden=[16, 16]", "ppo.num_envs=4", "ppo.unroll_length=16", "ppo.num_minibatches=2",
         "ppo.update_epochs=1", "ppo.total_steps=192", "run.chunk_iterations=3", "run.checkpoint_every=1",
         "run.eval_episodes=1", "temporal.window=2"]


def row_config(task: str, row: str, scale: str, seeds: int, steps: int | None):
    overrides = [f"run.seeds={seeds}"] + (SMOKE if scale == "smoke" else [])
    if steps is not None:
        overrides.append(f"ppo.total_steps={steps}")
    return load_config(CONFIGS / f"fetch-{task}" / f"{ROWS[row]}.yaml", overrides)


def reproduce_fetch_temporal(env: str = "fetch-pick-and-place", scale: str = "cpu", seeds: int = 2,
                             out: str | Path | None = None, results: str | Path | None = None, resume: bool = False,
                             eval_episodes: int | None = None, show_progress: bool = True,
                             steps: int | None = None, force: bool = False) -> Reproduction:
    """The four rows on `env` (fetch-pick-and-place or fetch-slide, or the short task), then the JSON in
    `results` (default `out`, default under runs/; a committed file there is refused unless `force`)."""
    from jaxphase.driver import run_training
    from jaxphase.evaluate import demonstrator_score, rule_score

    task = fetch_task(env)
    if scale not in SCALES:
        raise ConfigError(f"--scale {scale!r}: fetch-temporal allows {', '.join(SCALES)}")
    say = print if show_progress else (lambda *a, **k: None)
    out, results = output_dirs("fetch-temporal", scale, out, results, task)
    path = results / (f"fetch-temporal-{task}" + ("-smoke" if scale == "smoke" else "") + ".json")
    refuse_overwrite([path], force)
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
        spread = _se(sampled)
        rows[row] = {"preset": f"configs/fetch-{task}/{stem}.yaml", "assumes": assumes(cfg),
                     "policy_step_success": float(np.mean(sampled)), "policy_step_success_se": spread,
                     "policy_step_success_per_seed": sampled, "policy_step_success_mean_action": mean_action,
                     "seeds_at_beta_1": int(sum(b >= 1.0 for b in final_beta)), "final_beta_per_seed": final_beta,
                     "mean_training_success": float(np.mean(mean_training_success(curves))),
                     "mean_training_success_per_seed": mean_training_success(curves),
                     "mean_training_success_se": _se(mean_training_success(curves))}
        r = rows[row]
        say(f"    policy alone: per-step success {r['policy_step_success']:.3f} (seeds "
            f"{', '.join(f'{x:.3f}' for x in sampled)}), seeds at beta 1: {r['seeds_at_beta_1']}/{seeds}")
    cfg = row_config(task, "TP V1", scale, seeds, steps)
    horizon = cfg.env_horizon
    demo, demo_se = demonstrator_score(cfg, 16 * episodes)
    rule, rule_se = rule_score(cfg, 16 * episodes)
    summary = {
        "command": f"jaxphase reproduce fetch-temporal --env fetch-{task} --scale {scale} --seeds {seeds}"
                   + (f" --steps {steps}" if steps else ""),
        "env": f"fetch-{task}", "scale": scale, "seeds": seeds, "horizon": horizon,
        "demonstrator_return": demo, "demonstrator_return_se": demo_se,
        "demonstrator_step_success": demo / horizon, "rule_step_success": rule / horizon,
        "rule_step_success_se": rule_se / horizon, "rows": rows,
        "curriculum_effect": curriculum_effect(rows["TP V1"], rows["PPO + BC"]),
        "wall_s": round(time.perf_counter() - t0, 1),
        "machine": f"{cpu_cores()} cores",
        "definitions": {
            "demonstrator_return": "the noisy demonstrator's episode score (steps at the goal per episode, of the "
                                   "horizon) over 16 x eval episodes: the player TP mixes with",
            "policy_step_success": "mean over seeds of each seed's policy alone (actions sampled as in training) "
                                   "over eval episodes; _se: the seeds' standard error",
            "seeds_at_beta_1": "seeds whose beta ended at 1 (PPO and PPO + BC count as 1: no phasing)",
            "assumes": "what the row needs of the demonstrator: 'queryable rule' (a label in any state), "
                       "'act-only' (its actions while it plays, and q), 'none'",
            "curriculum_effect": "TP V1 minus PPO + BC (the same imitation term, no phasing), on the policy alone "
                                 "and on the mean training success; _se: the difference's standard error from "
                                 "the two rows' seed standard errors",
        },
    }
    results.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1))
    return Reproduction(summary, None, path)


def _se(values: list[float]) -> float:
    return float(np.std(values, ddof=1) / math.sqrt(len(values))) if len(values) > 1 else 0.0


def curriculum_effect(tp: dict, ppo_bc: dict) -> dict:
    """TP V1 minus PPO + BC on both scores, each with the standard error of the difference (independent seeds)."""
    out = {}
    for key in ("policy_step_success", "mean_training_success"):
        out[key] = tp[key] - ppo_bc[key]
        out[f"{key}_se"] = math.hypot(_se(tp[f"{key}_per_seed"]), _se(ppo_bc[f"{key}_per_seed"]))
    return out


def format_summary(summary: dict) -> str:
    lines = [f"{'row':<12} {'assumes':<15} {'policy alone':>13} {'per seed':>20} {'beta 1':>7} {'mean train':>11}"]
    for name, r in summary["rows"].items():
        seeds = ", ".join(f"{x:.3f}" for x in r["policy_step_success_per_seed"])
        lines.append(f"{name:<12} {r['assumes']:<15} {r['policy_step_success']:>13.3f} {seeds:>20} "
                     f"{r['seeds_at_beta_1']:>7} {r['mean_training_success']:>11.3f}")
    e = summary["curriculum_effect"]
    lines.append(f"TP V1 - PPO + BC: policy alone {e['policy_step_success']:+.3f} +- {e['policy_step_success_se']:.3f}, "
                 f"mean training {e['mean_training_success']:+.3f} +- {e['mean_training_success_se']:.3f}")
    lines.append(f"noisy demonstrator: per-step success {summary['demonstrator_step_success']:.3f}; clean rule "
                 f"{summary['rule_step_success']:.3f}")
    return "\n".join(lines)
