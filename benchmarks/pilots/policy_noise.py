"""Where a PyFlags policy's sampling noise costs: its final policy alone with sampled actions (as in training,
the reported score), with its most likely action, and with only the steering or only the fire decision taken
at its most likely value; the clean rule player and the 0.2-noisy demonstrator on the same protocol.

    python benchmarks/pilots/policy_noise.py runs/diag-v1 --episodes 256

RUN is a run directory of `jaxphase train` (a PyFlags PPO or temporal-phasing preset). Prints a Markdown
table (mean over seeds +- standard error from the episodes, then the per-seed means).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from jaxphase.config import ConfigError, load_config  # noqa: E402
from jaxphase.evaluate import demonstrator_score, rule_score  # noqa: E402
from jaxphase.reproduce.pyflags_temporal import ACTION_MODES, policy_episode_scores, standard_error  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--episodes", type=int, default=256, help="episodes per seed (the players: 4x)")
    args = ap.parse_args(argv)
    if not (args.run / "config.yaml").is_file():
        print(f"error: {args.run} is not a run directory (no config.yaml)", file=sys.stderr)
        return 2
    try:
        cfg = load_config(args.run / "config.yaml")
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{args.run}: {cfg.run.seeds} seeds, {args.episodes} episodes per seed\n")
    print("| actions | score +- s.e. | per seed |\n| --- | --- | --- |")
    for mode in ACTION_MODES:
        sc = policy_episode_scores(args.run, cfg, args.episodes, actions=mode)
        per_seed = ", ".join(f"{x:+.3f}" for x in sc.mean(axis=1))
        print(f"| policy, {mode} | {sc.mean():+.3f} +- {standard_error(sc):.3f} | {per_seed} |", flush=True)
    for name, (m, se) in (("clean rule player", rule_score(cfg, 4 * args.episodes)),
                          ("demonstrator (noisy rule)", demonstrator_score(cfg, 4 * args.episodes))):
        print(f"| {name} | {m:+.3f} +- {se:.3f} | |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
