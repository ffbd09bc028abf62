"""Is a shorter run the first part of a longer one? Per row, the logged metric of two reproductions compared over
the shorter run's iterations, and each row's final-10% window of the shorter length in both.

    python benchmarks/pilots/budget_prefix.py SHORT_DIR LONG_DIR [--key step_success]

SHORT_DIR and LONG_DIR are `jaxphase reproduce fetch-reward --out` directories (the same seeds, different
--steps). A row's schedule (w, the late phase, the learning rate) follows the update count, not the budget, so a
one-stage row of the shorter run should equal the longer run's first iterations bit for bit; the authors' chain
splits the budget into its stages, so its stages differ. Prints one line per run directory both hold; exit code 2
when the directories hold no run in common.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from jaxphase.logs import read_metrics


def per_seed(metrics: dict, key: str) -> list[np.ndarray]:
    """The metric per seed, in iteration order."""
    return [metrics[key][metrics["seed"] == s] for s in np.unique(metrics["seed"])]


def final_window(x: np.ndarray, fraction: float = 0.1) -> float:
    n = max(1, int(round(len(x) * fraction)))
    return float(np.mean(x[-n:]))


def compare(short: Path, long: Path, key: str) -> list[str]:
    lines = []
    for run in sorted(p for p in short.iterdir() if (p / "metrics.csv").is_file() and (long / p.name / "metrics.csv").is_file()):
        a, b = per_seed(read_metrics(run / "metrics.csv"), key), per_seed(read_metrics(long / run.name / "metrics.csv"), key)
        n = len(a[0])
        same = len(a) == len(b) and all(len(y) >= n and np.array_equal(x, y[:n], equal_nan=True) for x, y in zip(a, b))
        finals = lambda seeds: ", ".join(f"{final_window(s[:n]):.4f}" for s in seeds)
        verdict = "identical to the longer run's first ones" if same else "differs"
        lines.append(f"{run.name}: {n} iterations, {verdict}; final 10% of {n}: {finals(a)} (short) / {finals(b)} (long)")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("short", type=Path)
    parser.add_argument("long", type=Path)
    parser.add_argument("--key", default="step_success")
    args = parser.parse_args(argv)
    lines = compare(args.short, args.long, args.key) if args.short.is_dir() and args.long.is_dir() else []
    if not lines:
        print(f"budget_prefix: {args.short} and {args.long} hold no run (metrics.csv) in common", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
