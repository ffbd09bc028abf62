"""Where a reproduction writes its figure, JSON and table, and the guard that keeps it from overwriting a
committed result.

By default a reproduction writes under runs/ (its `--out`, `runs/reproduce-<experiment>[-<task>]-<scale>`);
it writes into docs/results only when `--results` names that directory, and even then it refuses, before any
training, to overwrite a file committed to git unless `--force` is given.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from typing import Iterable

from jaxphase.config import ConfigError

RUNS = Path("runs")
COMMITTED = ("docs", "results")  # outside a git checkout, an existing file under this counts as committed


def default_out(experiment: str, scale: str, task: str | None = None) -> Path:
    """The run directory of a reproduction when `--out` is not given: runs/reproduce-<experiment>[-<task>]-<scale>."""
    return RUNS / "-".join(["reproduce", experiment, *([task] if task else []), scale])


def output_dirs(experiment: str, scale: str, out: str | Path | None, results: str | Path | None,
                task: str | None = None) -> tuple[Path, Path]:
    """(run directory, results directory): `out` or the default under runs/, and `results` or the run directory."""
    out = Path(out) if out else default_out(experiment, scale, task)
    return out, Path(results) if results else out


def is_committed(path: str | Path) -> bool:
    """Whether `path` is an existing file that git tracks (`git ls-files --error-unmatch`); outside a git
    checkout (or without git), whether it is an existing file under a docs/results directory."""
    path = Path(path)
    if not path.is_file():
        return False
    try:
        done = subprocess.run(["git", "-C", str(path.parent.resolve()), "ls-files", "--error-unmatch", "--", path.name],
                              capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        done = None
    if done is not None and done.returncode in (0, 1):  # 0: tracked, 1: in a checkout but not tracked
        return done.returncode == 0
    parts = path.resolve().parts
    return any(parts[i:i + len(COMMITTED)] == COMMITTED for i in range(len(parts)))


def refuse_overwrite(paths: Iterable[str | Path], force: bool) -> None:
    """A ConfigError naming the first of `paths` that is committed, unless `force`."""
    if force:
        return
    for path in paths:
        if is_committed(path):
            raise ConfigError(f"--results: {path} is a committed result; add --force to overwrite it, or write "
                              f"elsewhere (the default, under runs/)")
