"""Learning-curve PNGs: a metric against env steps, mean and spread (min..max) over seeds (per grid point
for `jaxphase sweep`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def learning_curve(metrics: dict[str, np.ndarray], out: Path, key: str, title: str, smooth: int = 5,
                   secondary: str | None = None, reference: tuple[float, str] | None = None) -> Path:
    """`key` against env steps; with `secondary` (e.g. "beta") a second panel below it, unsmoothed;
    `reference` = (value, label) draws a dashed line on the first panel (e.g. the demonstrator's score)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(key, smooth)] + ([(secondary, 1)] if secondary else [])
    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 4 * len(panels)), sharex=True, squeeze=False)
    if reference is not None:
        axes[0, 0].axhline(reference[0], color="k", ls="--", lw=1, label=reference[1])
    for ax, (k, sm) in zip(axes[:, 0], panels):
        _panel(ax, metrics, k, sm)
    return _finish(fig, axes, title, out)


def _panel(ax, metrics: dict[str, np.ndarray], key: str, smooth: int) -> None:
    import warnings

    steps = np.unique(metrics["env_steps"])
    seeds = np.unique(metrics["seed"]).astype(int)
    grid = np.full((len(seeds), len(steps)), np.nan)
    index = {s: i for i, s in enumerate(steps)}
    for st, sd, v in zip(metrics["env_steps"], metrics["seed"], metrics[key]):
        grid[int(sd), index[st]] = v
    grid = _carry_and_smooth(grid, smooth)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(grid, axis=0)
    ax.plot(steps, mean, label=f"mean of {len(seeds)} seed(s)")
    if len(seeds) > 1:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            ax.fill_between(steps, np.nanmin(grid, axis=0), np.nanmax(grid, axis=0), alpha=0.25, label="min..max")
    label = key.replace("_", " ").replace("episode ", "")
    ax.set_ylabel(f"{label} (last {smooth} iterations)" if smooth > 1 else label)
    ax.grid(alpha=0.3)
    ax.legend()


def _carry_and_smooth(grid: np.ndarray, smooth: int) -> np.ndarray:
    """Rows of per-iteration values (seeds, iterations): the last finished-episode value carried forward over
    iterations where no episode ended, then (smooth > 1) a trailing mean over the last `smooth` iterations."""
    grid = np.array(grid, dtype=float)
    for row in grid:
        last = np.nan
        for i, v in enumerate(row):
            last = v if not np.isnan(v) else last
            row[i] = last
    if smooth > 1:  # trailing mean over the last `smooth` iterations (no padding at the edges)
        grid = np.array([[np.nanmean(r[max(0, i - smooth + 1): i + 1]) if np.any(~np.isnan(r[max(0, i - smooth + 1): i + 1]))
                          else np.nan for i in range(len(r))] for r in grid])
    return grid


def sweep_curves(steps: np.ndarray, metrics: dict[str, np.ndarray], labels: list[str], out: Path, key: str,
                 title: str, secondary: str | None = None, smooth: int = 5) -> Path:
    """`jaxphase sweep`'s figure: one curve per grid point (mean over seeds, min..max band) of `key` against
    env steps (per seed); metrics[k] is (points, seeds, iterations). `secondary` (e.g. "beta") adds a panel."""
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(key, smooth)] + ([(secondary, 1)] if secondary else [])
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 4 * len(panels)), sharex=True, squeeze=False)
    colours = plt.get_cmap("viridis" if len(labels) > 10 else "tab10")
    for ax, (k, sm) in zip(axes[:, 0], panels):
        for p, label in enumerate(labels):
            grid = _carry_and_smooth(metrics[k][p], sm)
            colour = colours(p / max(len(labels) - 1, 1)) if len(labels) > 10 else colours(p)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                ax.plot(steps, np.nanmean(grid, axis=0), color=colour, lw=1.2, label=label)
                if grid.shape[0] > 1:
                    ax.fill_between(steps, np.nanmin(grid, axis=0), np.nanmax(grid, axis=0), color=colour, alpha=0.12)
        name = k.replace("_", " ").replace("episode ", "")
        ax.set_ylabel(f"{name} (last {sm} iterations)" if sm > 1 else name)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=2 if len(labels) > 8 else 1, title="mean over seeds, min..max band",
                      title_fontsize=7)
    return _finish(fig, axes, title, out)


def _finish(fig, axes, title: str, out: str | Path) -> Path:
    """Title, shared x label, layout; write `out` and close the figure."""
    import matplotlib.pyplot as plt

    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("env steps (per seed)")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
