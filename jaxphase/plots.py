"""Learning-curve PNGs: a metric against env steps, mean and spread (min..max) over seeds."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def learning_curve(metrics: dict[str, np.ndarray], out: Path, key: str, title: str, smooth: int = 5) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.unique(metrics["env_steps"])
    seeds = np.unique(metrics["seed"]).astype(int)
    grid = np.full((len(seeds), len(steps)), np.nan)
    index = {s: i for i, s in enumerate(steps)}
    for st, sd, v in zip(metrics["env_steps"], metrics["seed"], metrics[key]):
        grid[int(sd), index[st]] = v
    # Carry the last finished-episode value forward over iterations where no episode ended.
    for row in grid:
        last = np.nan
        for i, v in enumerate(row):
            last = v if not np.isnan(v) else last
            row[i] = last
    if smooth > 1:  # trailing mean over the last `smooth` iterations (no padding at the edges)
        grid = np.array([[np.nanmean(r[max(0, i - smooth + 1): i + 1]) if np.any(~np.isnan(r[max(0, i - smooth + 1): i + 1]))
                          else np.nan for i in range(len(r))] for r in grid])
    fig, ax = plt.subplots(figsize=(7, 4))
    with np.errstate(all="ignore"):
        import warnings

        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(grid, axis=0)
    ax.plot(steps, mean, label=f"mean of {len(seeds)} seed(s)")
    if len(seeds) > 1:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ax.fill_between(steps, np.nanmin(grid, axis=0), np.nanmax(grid, axis=0), alpha=0.25, label="min..max")
    ax.set_xlabel("env steps (per seed)")
    ax.set_ylabel(f"{key.replace('_', ' ').replace('episode ', '')} (last {smooth} iterations)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
