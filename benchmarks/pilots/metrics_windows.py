"""A run's logged metric in windows of env steps, per seed, as the markdown tables of docs/results.md.

    python benchmarks/pilots/metrics_windows.py RUN [RUN ...] [--key step_success] [--window 102400] [--digits 3]

Each cell is the mean of the metric over the iterations whose env steps (per seed) fall in the window, one value
per seed joined by " / "; iterations where the metric is not logged (NaN) are left out, and a window with none
reads "-". Exit code 2 for a directory that is not a run or a metric the runs do not log.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from jaxphase.logs import read_metrics


def window_means(metrics: dict, key: str, window: int) -> list[list[float]]:
    """[seed][window] means of `key` over iterations with env_steps in ((i * window), (i + 1) * window]."""
    steps, seeds, values = metrics["env_steps"], metrics["seed"], metrics[key]
    n = int(np.ceil(np.nanmax(steps) / window))
    out = []
    for s in np.unique(seeds).astype(int):
        row = []
        for i in range(n):
            pick = (seeds == s) & (steps > i * window) & (steps <= (i + 1) * window) & ~np.isnan(values)
            row.append(float(np.mean(values[pick])) if pick.any() else float("nan"))
        out.append(row)
    return out


def table(runs: list[Path], key: str, window: int, digits: int = 3) -> str:
    rows = {run.name: window_means(read_metrics(run / "metrics.csv"), key, window) for run in runs}
    n = max(len(r[0]) for r in rows.values())
    head = [f"{i * window // 1000:,}k-{(i + 1) * window // 1000:,}k" for i in range(n)]
    lines = [f"| run ({key}, per seed) | " + " | ".join(head) + " |", "| --- |" + " --- |" * n]
    for name, per_seed in rows.items():
        cells = []
        for i in range(n):
            vals = [r[i] if i < len(r) else float("nan") for r in per_seed]
            cells.append("-" if all(np.isnan(vals)) else " / ".join(f"{v:.{digits}f}" for v in vals))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--key", default="step_success")
    parser.add_argument("--window", type=int, default=102_400, help="env steps per seed in a window")
    parser.add_argument("--digits", type=int, default=3)
    args = parser.parse_args(argv)
    for run in args.runs:
        if not (run / "metrics.csv").is_file():
            print(f"metrics_windows: error: {run} is not a run directory (no metrics.csv)", file=sys.stderr)
            return 2
    if args.window <= 0:
        print(f"metrics_windows: error: --window {args.window}: must be > 0", file=sys.stderr)
        return 2
    missing = [run for run in args.runs if args.key not in read_metrics(run / "metrics.csv")]
    if missing:
        print(f"metrics_windows: error: {missing[0]} logs no {args.key!r}", file=sys.stderr)
        return 2
    print(table(args.runs, args.key, args.window, args.digits))
    return 0


if __name__ == "__main__":
    sys.exit(main())
