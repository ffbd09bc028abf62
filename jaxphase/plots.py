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
    if smooth > 1 and grid.shape[1] >= smooth:
        kernel = np.ones(smooth) / smooth
        grid = np.array([np.convolve(np.nan_to_num(r, nan=np.nanmean(r) if np.any(~np.isnan(r)) else 0.0), kernel,
                                     mode="same") for r in grid])
    fig, ax = plt.subplots(figsize=(7, 4))
    mean = np.nanmean(grid, axis=0)
    ax.plot(steps, mean, label=f"mean of {len(seeds)} seed(s)")
    if len(seeds) > 1:
        ax.fill_between(steps, np.nanmin(grid, axis=0), np.nanmax(grid, axis=0), alpha=0.25, label="min..max")
    ax.set_xlabel("env steps")
    ax.set_ylabel(key.replace("_", " "))
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
