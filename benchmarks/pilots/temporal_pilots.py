"""Temporal-phasing pilots on PyFlags: named variants of one preset, same seeds and budget, one table.

Each variant is a list of `--set` overrides of the base preset (default configs/pyflags/temporal_appendix_cpu.yaml,
the appendix-faithful V1).
Every variant trains through the same driver as `jaxphase train` (runs/pilots/<group>/<name>, with logs and
checkpoints; a finished variant is not retrained) and is measured the same way:
  beta at the end (per seed), the window score over the last 10% of episodes, the final policy alone
  (beta = 1, sampled actions, --episodes per seed; mean and standard error), and over the last 10% of
  iterations the mean log(pi/q) on demonstrator steps and the mean |policy mean - rule action|.

    python benchmarks/pilots/temporal_pilots.py imitation --steps 3000000 --seeds 2
    python benchmarks/pilots/temporal_pilots.py imitation --only sil-rule,awr-rule

Prints a Markdown table (the rows of docs/results.md's pilot tables) and writes it with the numbers as JSON
beside the runs. The groups below are the pilots of docs/results.md, so each row there can be rerun.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

def _every_step(loss: str, coef: float, target: str = "rule", *extra: str) -> list[str]:
    """The overrides of an imitation term on every step (DAgger's labels): its loss, weight and label."""
    return [f"temporal.demo_loss={loss}", f"temporal.imitation_coef={coef}", f"temporal.bc_target={target}",
            "temporal.imitation_steps=all", *extra]


GROUPS: dict[str, dict[str, list[str]]] = {
    # Which imitation objective (temporal.demo_loss), on the shipped CPU preset (appendix-faithful otherwise).
    "imitation": {
        "is (appendix)": [],
        "sil": ["temporal.demo_loss=sil", "temporal.imitation_coef=0.5"],
        "sil-rule": ["temporal.demo_loss=sil", "temporal.imitation_coef=0.5", "temporal.bc_target=rule"],
        "sil-rule fixed-std": ["temporal.demo_loss=sil", "temporal.imitation_coef=0.5", "temporal.bc_target=rule",
                                "temporal.imitation_log_std=fixed"],
        "sil-rule all-steps": ["temporal.demo_loss=sil", "temporal.imitation_coef=0.5", "temporal.bc_target=rule",
                                "temporal.imitation_steps=all"],
        "awr-rule": ["temporal.demo_loss=awr", "temporal.imitation_coef=0.5", "temporal.bc_target=rule"],
        "dapg-rule": ["temporal.demo_loss=dapg", "temporal.imitation_coef=0.5", "temporal.bc_target=rule"],
    },
    # The strength of the imitation term that anchors every step (the choice of "imitation").
    "anchor": {
        "all-steps coef 0.5": _every_step("sil", 0.5),
        "all-steps coef 2": _every_step("sil", 2.0),
        "all-steps bc coef 2": _every_step("bc", 2.0),
        "all-steps coef 2 ent 0.001": _every_step("sil", 2.0, "rule", "ppo.ent_coef=0.001"),
    },
    # How hard the rule labels pull, and what they say (2026-12-19/20): the old default's policy alone lost most
    # in its fire decision (benchmarks/pilots/policy_noise.py). The rule's fire label spikes to 1 for the one step the
    # gun is loaded (then 0 for 100 steps of reload, where the game ignores fire): rule_intent labels fire = 1
    # through the reload, the same play.
    "dagger": {
        "sil coef 2 (default)": _every_step("sil", 2.0),
        "bc coef 2": _every_step("bc", 2.0),
        "bc coef 10": _every_step("bc", 10.0),
        "sil coef 10": _every_step("sil", 10.0),
        "sil coef 2 rule_intent": _every_step("sil", 2.0, "rule_intent"),
        "bc coef 2 rule_intent": _every_step("bc", 2.0, "rule_intent"),
    },
    # The authors' code, all switches and each alone on top of the appendix preset.
    "authors": {
        "authors (all)": ["@configs/pyflags/temporal_authors_cpu.yaml"],
        "double+free+running-mean": ["temporal.beta_update=double", "temporal.free_first_window=true",
                                     "temporal.pass_bar=running_mean"],
        "constant-q per-step-noise": ["temporal.demo_noise_mode=per_step", "temporal.demo_jitter=0.0",
                                       "temporal.demo_q=constant"],
        "authors' Z": ["temporal.z_form=authors", "temporal.log_z=minimise", "temporal.w_r_adapt=false"],
        "reward x100": ["temporal.reward_scale=100.0"],
    },
}


def select_variants(variants: dict[str, list[str]], only: str) -> dict[str, list[str]]:
    """The variants named in `only` (comma-separated; empty: all); ValueError naming an unknown one."""
    if not only:
        return variants
    names = [n.strip() for n in only.split(",")]
    unknown = [n for n in names if n not in variants]
    if unknown:
        raise ValueError(f"--only: unknown variant {unknown[0]!r}; allowed: {', '.join(variants)}")
    return {n: variants[n] for n in names}


def parse_variant(overrides: list[str], base: Path) -> tuple[Path, list[str]]:
    """A leading '@PATH' names another base preset for this variant."""
    if overrides and overrides[0].startswith("@"):
        return ROOT / overrides[0][1:], overrides[1:]
    return base, overrides


def measure(run: Path, cfg, episodes: int) -> dict:
    from jaxphase.logs import read_metrics
    from jaxphase.reproduce.pyflags_temporal import episode_curves, final_window, policy_episode_scores, standard_error, tail_mean

    metrics = read_metrics(run / "metrics.csv")
    curves = episode_curves(metrics)
    scores = policy_episode_scores(run, cfg, episodes)
    return {
        "final_beta_per_seed": [float(c["beta"][-1]) for c in curves],
        "window_score_per_seed": [final_window(c) for c in curves],
        "policy_score": float(scores.mean()), "policy_score_se": standard_error(scores),
        "policy_score_per_seed": [float(x) for x in scores.mean(axis=1)],
        "demo_log_rho_per_seed": tail_mean(metrics, "demo_log_rho"),
        "rule_distance_per_seed": tail_mean(metrics, "rule_distance"),
        "entropy_per_seed": tail_mean(metrics, "entropy"),
    }


def fmt(values, spec: str = "+.2f") -> str:
    return ", ".join("nan" if math.isnan(v) else format(v, spec) for v in values)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("group", choices=sorted(GROUPS))
    ap.add_argument("--base", default="configs/pyflags/temporal_appendix_cpu.yaml")
    ap.add_argument("--steps", type=int, default=3_000_000, help="env steps per seed")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--episodes", type=int, default=128, help="policy-alone episodes per seed")
    ap.add_argument("--only", default="", help="comma-separated variant names")
    ap.add_argument("--set", action="append", default=[], help="an override added to every variant")
    ap.add_argument("--out", default="runs/pilots")
    args = ap.parse_args(argv)

    from jaxphase.config import ConfigError, load_config
    from jaxphase.driver import run_training
    from jaxphase.evaluate import demonstrator_score

    try:
        variants = select_variants(GROUPS[args.group], args.only)
    except ValueError as err:
        print(err, file=sys.stderr)
        return 2
    out = Path(args.out) / args.group
    common = [f"ppo.total_steps={args.steps}", f"run.seeds={args.seeds}", *args.set]
    try:
        configs = {n: load_config(*(lambda b, o: (b, o + common))(*parse_variant(v, ROOT / args.base)))
                   for n, v in variants.items()}
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    results = {}
    for name, cfg in configs.items():
        run = out / name.replace(" ", "_").replace("(", "").replace(")", "").replace(",", "").replace("'", "")
        t0 = time.perf_counter()
        done = (run / "summary.json").is_file()
        if not done:
            print(f"[{name}] training {cfg.ppo.total_steps:,} steps x {cfg.run.seeds} seeds -> {run}", file=sys.stderr)
            run_training(cfg, run, resume=(run / "checkpoints").is_dir(), show_progress=True)
        results[name] = {"overrides": variants[name], **measure(run, cfg, args.episodes),
                         "wall_s": round(time.perf_counter() - t0, 1), "retrained": not done}
        r = results[name]
        print(f"[{name}] beta {fmt(r['final_beta_per_seed'], '.1f')}, policy alone {r['policy_score']:+.3f} "
              f"+- {r['policy_score_se']:.3f}", file=sys.stderr)
    demo, demo_se = demonstrator_score(next(iter(configs.values())), 4 * args.episodes)
    lines = [f"pilots `{args.group}`: {args.steps:,} steps x {args.seeds} seeds; demonstrator {demo:+.3f} +- {demo_se:.3f}",
             "", "| variant | beta at the end | window score, last 10% | policy alone (+- s.e.) | log pi/q on demo steps "
             "| rule distance | entropy |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, r in results.items():
        lines.append(f"| {name} | {fmt(r['final_beta_per_seed'], '.1f')} | {fmt(r['window_score_per_seed'])} | "
                     f"{r['policy_score']:+.3f} +- {r['policy_score_se']:.3f} | {fmt(r['demo_log_rho_per_seed'], '.1f')} | "
                     f"{fmt(r['rule_distance_per_seed'], '.2f')} | {fmt(r['entropy_per_seed'], '.1f')} |")
    table = "\n".join(lines)
    print(table)
    out.mkdir(parents=True, exist_ok=True)
    (out / "pilots.json").write_text(json.dumps({"steps": args.steps, "seeds": args.seeds, "demonstrator": demo,
                                                 "demonstrator_se": demo_se, "results": results}, indent=1))
    (out / "pilots.md").write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
