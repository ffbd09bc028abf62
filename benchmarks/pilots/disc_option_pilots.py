"""Discriminator-option pilots of docs/results.md (issue 21): which option keeps the AIRL discriminator informative.

    python benchmarks/pilots/disc_option_pilots.py [--steps 204800] [--seeds 2] [--only NAME,NAME]
    python benchmarks/pilots/disc_option_pilots.py --base configs/fetch-pick-and-place/reward_warm_cpu.yaml \
        --init-from runs/reproduce/warm-start --out runs/pilots/disc-warm [--only ...]

Each variant is a list of `--set` overrides of the base preset (default
configs/fetch-pick-and-place/reward_cpu.yaml: the appendix-faithful RP V1 from scratch, whose discriminator
separates policy from demonstrations at 0.999 by mid-run). With `--init-from RUN` every variant starts from that
run's parameters (the reproduction's shared warm start, `jaxphase reproduce fetch-reward`'s `warm-start`; its
`pretrain:` block is switched off, as the reproduction does), and the reference row, PPO on the sparse reward
from the same start (`method=ppo`), is available to compare with. Every variant trains through the same driver as
`jaxphase train` (runs/pilots/disc/<name>, with logs and checkpoints; a finished variant is not retrained), on
the same seeds and budget, and is measured from its metrics.csv, per seed:
  the discriminator's accuracy on policy and demonstration transitions (mean of its last 10% of updates),
  the mean dense reward per step over the first and the last 10% of iterations (how much signal is left),
  the policy's entropy over the first and the last 10%, and the per-step success over the last 10%.

Prints a Markdown table (the rows of docs/results.md's table) and writes it with the numbers as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks" / "pilots"))

from temporal_pilots import select_variants  # noqa: E402

VARIANTS: dict[str, list[str]] = {
    "appendix (none)": [],
    "grad penalty 10": ["reward.disc_grad_penalty=10"],
    "grad penalty 0.1": ["reward.disc_grad_penalty=0.1"],  # 10 silences it (2026-12-21 pilot); a weaker weight
    "label smoothing 0.2": ["reward.disc_label_smoothing=0.2"],
    "replay 8 rollouts": ["reward.disc_replay=8"],
    "authors': 4 steps, lr 7e-5": ["reward.disc_epochs=4", "reward.disc_learning_rate=0.00007"],
    # a start that plays at the floor (BC without DAgger) may need more of the dense reward than the preset's 0.15
    "w_init 0.5": ["reward.w_init=0.5"],
    # issue 38: the dense reward at full weight, kept only until the sparse reward appears (per-step success 0.1,
    # three times the zero-action floor), then the sparse reward alone
    "w 1 until success 0.1": ["reward.w_init=1.0", "reward.dense_until=target_reward", "reward.dense_until_level=0.1"],
    # issue 38: fewer demonstrations for the discriminator (the preset's 1,536 / 96)
    "16 demonstrations": ["reward.demo_episodes=16"],
    # the reference: no dense reward at all (its discriminator columns are nan)
    "PPO (sparse reward alone)": ["method=ppo"],
}
REFERENCE = ("PPO (sparse reward alone)",)
PRETRAIN_OFF = ["pretrain.bc_steps=0", "pretrain.value_steps=0", "pretrain.dagger_rounds=0"]


def measure(run: Path) -> dict:
    from jaxphase.logs import read_metrics
    from jaxphase.reproduce.pyflags_temporal import window_mean as per_seed_window_mean

    m = read_metrics(run / "metrics.csv")

    def window_mean(metrics, key, fraction, head):  # a PPO run has no discriminator metrics
        if key not in metrics:
            return [math.nan] * len(np.unique(metrics["seed"]))
        return per_seed_window_mean(metrics, key, fraction, head=head)

    return {
        "disc_acc_policy_per_seed": window_mean(m, "disc_acc_policy", 0.1, head=False),
        "disc_acc_demo_per_seed": window_mean(m, "disc_acc_demo", 0.1, head=False),
        "dense_reward_first_per_seed": window_mean(m, "dense_reward", 0.1, head=True),
        "dense_reward_last_per_seed": window_mean(m, "dense_reward", 0.1, head=False),
        "entropy_first_per_seed": window_mean(m, "entropy", 0.1, head=True),
        "entropy_last_per_seed": window_mean(m, "entropy", 0.1, head=False),
        "step_success_last_per_seed": window_mean(m, "step_success", 0.1, head=False),
        # the mean over all updates: the success of the training episodes, the cost of learning (issue 38)
        "mean_training_success_per_seed": window_mean(m, "step_success", 1.0, head=False),
        # the first update at which the dense reward's weight was 0 (None: never), e.g. reward.dense_until's stop
        "first_update_w_zero_per_seed": first_update_w_zero(m),
    }


def first_update_w_zero(metrics: dict) -> list:
    if "w" not in metrics:
        return [None] * len(np.unique(metrics["seed"]))
    out = []
    for seed in np.unique(metrics["seed"]):
        rows = metrics["seed"] == seed
        zero = np.flatnonzero(np.asarray(metrics["w"])[rows] <= 0.0)
        out.append(None if zero.size == 0 else int(np.asarray(metrics["iteration"])[rows][zero[0]]))
    return out


def train_wall_s(run: Path) -> float:
    """The run's training wall time, from its log (the driver's last logged wall_s)."""
    from jaxphase.logs import read_metrics

    return round(float(np.nanmax(read_metrics(run / "metrics.csv")["wall_s"])), 1)


def fmt(values, spec: str = ".3f") -> str:
    return ", ".join("nan" if math.isnan(v) else format(v, spec) for v in values)


def table(results: dict, steps: int, seeds: int, base: str) -> str:
    lines = [f"disc option pilots: {base}, {steps:,} steps x {seeds} seeds (per seed)", "",
             "| variant | disc. accuracy policy / demo, last 10% | dense reward per step, first -> last 10% | "
             "entropy first -> last | per-step success, last 10% (mean) | mean training success (mean) | "
             "training time |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, r in results.items():
        acc = "; ".join(f"{p:.3f} / {d:.3f}" for p, d in zip(r["disc_acc_policy_per_seed"], r["disc_acc_demo_per_seed"]))
        dense = "; ".join(f"{a:.3f} -> {b:.3f}" for a, b in
                          zip(r["dense_reward_first_per_seed"], r["dense_reward_last_per_seed"]))
        ent = "; ".join(f"{a:.1f} -> {b:.1f}" for a, b in zip(r["entropy_first_per_seed"], r["entropy_last_per_seed"]))
        succ = r["step_success_last_per_seed"]
        train = r["mean_training_success_per_seed"]
        lines.append(f"| {name} | {acc} | {dense} | {ent} | {fmt(succ)} ({np.mean(succ):.3f}) | {fmt(train)} "
                     f"({np.mean(train):.3f}) | {r['wall_s']:.0f} s |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="configs/fetch-pick-and-place/reward_cpu.yaml")
    ap.add_argument("--steps", type=int, default=204_800, help="env steps per seed")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--only", default="", help="comma-separated variant names")
    ap.add_argument("--set", action="append", default=[], help="an override added to every variant")
    ap.add_argument("--init-from", default=None, help="a run directory every variant starts from (the warm start)")
    ap.add_argument("--out", default="runs/pilots/disc")
    args = ap.parse_args(argv)

    from jaxphase.config import ConfigError, load_config
    from jaxphase.driver import run_training

    try:
        variants = select_variants(VARIANTS, args.only)
    except ValueError as err:
        print(err, file=sys.stderr)
        return 2
    if args.init_from is not None and not (Path(args.init_from) / "checkpoints").is_dir():
        print(f"--init-from: {args.init_from} is not a run directory (no checkpoints/ in it)", file=sys.stderr)
        return 2
    common = [f"ppo.total_steps={args.steps}", f"run.seeds={args.seeds}",
              *(PRETRAIN_OFF if args.init_from is not None else []), *args.set]
    try:
        configs = {n: load_config(ROOT / args.base, v + common) for n, v in variants.items()}
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if any(c.method != "reward" for n, c in configs.items() if n not in REFERENCE):
        print(f"--base: {args.base} is not a reward-phasing preset (method must be reward)", file=sys.stderr)
        return 2
    out = Path(args.out)
    results = {}
    for name, cfg in configs.items():
        run = out / "".join(ch if ch.isalnum() or ch in "-." else "_" for ch in name)
        done = (run / "summary.json").is_file()
        if not done:
            print(f"[{name}] training {cfg.ppo.total_steps:,} steps x {cfg.run.seeds} seeds -> {run}", file=sys.stderr)
            resume = (run / "checkpoints").is_dir()
            run_training(cfg, run, resume=resume, show_progress=True,
                         init_from=None if resume or args.init_from is None else args.init_from)
        results[name] = {"overrides": variants[name], **measure(run), "wall_s": train_wall_s(run),
                         "retrained": not done}
    base = args.base + ("" if args.init_from is None else f", from {args.init_from}")
    text = table(results, args.steps, args.seeds, base)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "pilots.json").write_text(json.dumps({"base": args.base, "init_from": args.init_from,
                                                 "steps": args.steps, "seeds": args.seeds,
                                                 "results": results}, indent=1))
    (out / "pilots.md").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
