"""`jaxphase sweep --resume`: a sweep SIGKILLed after its first checkpoint, then resumed, writes the same
sweep.csv and sweep.json as an unkilled sweep, every cell but wall time; and the one-line refusals.

The sweep is tiny (2 points x 2 seeds of temporal phasing on PyFlags, 6 chunks of one iteration, a checkpoint
after each): both swept keys reach the state the checkpoint carries (the learning rate sits in the optimiser
state, the threshold moves beta), and the seeds' RNG keys go on from the checkpoint. Every run goes through
the real CLI in a subprocess; the refusals run in this process and stop before anything is compiled.

The three processes share one JAX compilation cache (a directory of this module's): the unkilled sweep
compiles the program, the killed and the resumed one load it (31 s -> 14 s of CPU each on 2 cores). A cache
entry is keyed by the program's text, so a resumed sweep that traced another program would still compile its
own; what the cache skips is XLA compiling the same program again (tests/test_training_reliability.py
compares fresh compiles across processes).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from jaxphase.cli import main

ROOT = Path(__file__).resolve().parents[1]
CHUNKS = 6
TINY = {
    "method": "temporal",
    "env": {"name": "pyflags", "horizon": 48, "opponent_noise": 0.2},
    "network": {"hidden": [16, 16]},
    "ppo": {"num_envs": 4, "unroll_length": 48, "num_minibatches": 2, "update_epochs": 1,
            "total_steps": CHUNKS * 192},
    "temporal": {"window": 2, "demo_jitter": 0.1},
    "run": {"seeds": 2, "chunk_iterations": 1, "checkpoint_every": 1, "keep_checkpoints": 3},
}
GRID = ["--grid", "ppo.learning_rate=1e-3", "--grid", "temporal.threshold=-0.5,0.5"]  # 2 points
WALL = {"wall_s"}  # the only columns a resumed sweep may write differently
JSON_WALL = {"sps", "compile_s"}


@pytest.fixture(scope="module")
def preset(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("preset") / "tiny_sweep.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


def _command(preset: Path, out: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "jaxphase.cli", "sweep", str(preset), *GRID, "--out", str(out), "--quiet", *extra]


@pytest.fixture(scope="module")
def cache_env(tmp_path_factory) -> dict[str, str]:
    """The environment of the CLI's processes: this one's, with a compilation cache that keeps every program."""
    return {**os.environ, "JAX_COMPILATION_CACHE_DIR": str(tmp_path_factory.mktemp("jax-cache")),
            "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0", "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0"}


@pytest.fixture(scope="module")
def straight(preset, cache_env, tmp_path_factory) -> Path:
    """The unkilled sweep."""
    out = tmp_path_factory.mktemp("straight") / "sweep"
    done = subprocess.run(_command(preset, out), cwd=ROOT, env=cache_env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    return out


def _rows(out: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in WALL} for r in csv.DictReader((out / "sweep.csv").open())]


def _figures(out: Path) -> str:
    """sweep.json without its timings, as text (NaN compares equal as text)."""
    summary = json.loads((out / "sweep.json").read_text())
    return json.dumps({k: v for k, v in summary.items() if k not in JSON_WALL}, sort_keys=True)


def _checkpoints(out: Path) -> list[int]:
    """The finished checkpoints (orbax renames a step's directory to its number once it is whole)."""
    folder = out / "checkpoints"
    return sorted(int(p.name) for p in folder.iterdir() if p.name.isdigit()) if folder.is_dir() else []


def test_sigkill_after_a_checkpoint_then_resume_equals_the_unkilled_sweep(preset, straight, cache_env, tmp_path):
    out = tmp_path / "killed"
    log = (tmp_path / "killed.err").open("w")
    proc = subprocess.Popen(_command(preset, out), cwd=ROOT, env=cache_env, stdout=subprocess.DEVNULL, stderr=log)
    deadline = time.time() + 240
    while time.time() < deadline and not _checkpoints(out):
        assert proc.poll() is None, (tmp_path / "killed.err").read_text()
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    log.close()
    steps = _checkpoints(out)
    assert steps and max(steps) < CHUNKS, f"the sweep was not interrupted: checkpoints {steps}"
    assert not (out / "sweep.json").exists()
    # As if the kill had also cut a row in half: rows past the checkpoint are dropped, whole or not.
    with (out / "sweep.csv").open("a") as f:
        f.write(f"0,0.001,-0.5,1,{CHUNKS + 1},9")

    done = subprocess.run(_command(preset, out, "--resume"), cwd=ROOT, env=cache_env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert "resumed from checkpoint" in done.stderr
    resumed, unkilled = _rows(out), _rows(straight)
    assert len(unkilled) == 2 * 2 * CHUNKS
    assert resumed == unkilled  # every cell, written as the same text (the float32 values bit for bit)
    assert _figures(out) == _figures(straight)
    assert _checkpoints(out)[-1] == _checkpoints(straight)[-1] == CHUNKS
    # wall_s goes on from the killed process's time: never falls back at the checkpoint
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    for point in ("0", "1"):
        wall = [float(r["wall_s"]) for r in rows if r["point"] == point and r["seed"] == "0"]
        assert len(wall) == CHUNKS and all(b >= a for a, b in zip(wall, wall[1:])), wall


def _snapshot(out: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(out)): (p.stat().st_size, p.stat().st_mtime_ns) for p in out.rglob("*") if p.is_file()}


REFUSED = [
    (["--set", "ppo.ent_coef=0.02"], "the config differs", "ppo.ent_coef"),
    (["--seeds", "3"], "the config differs", "run.seeds"),
    (["--set", "ppo.total_steps=2304"], "the config differs", "ppo.total_steps"),
    (["--grid-values", "temporal.threshold=-0.5,0.25"], "the grid differs", "temporal.threshold=-0.5,0.25"),
    (["--grid-order"], "the grid differs", "same order"),
]


@pytest.mark.parametrize("change,what,needle", REFUSED)
def test_resume_of_another_config_or_grid_is_refused_in_one_line(preset, straight, tmp_path, capsys, change, what,
                                                                 needle):
    out = tmp_path / "sweep"
    shutil.copytree(straight, out)
    before = _snapshot(out)
    grid = GRID
    if change[0] == "--grid-values":
        grid, change = ["--grid", "ppo.learning_rate=1e-3", "--grid", change[1]], []
    elif change[0] == "--grid-order":
        grid, change = GRID[2:] + GRID[:2], []
    assert main(["sweep", str(preset), *grid, "--out", str(out), "--quiet", "--resume", *change]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert what in err and needle in err, err
    assert _snapshot(out) == before  # refused before anything was written


def test_resume_where_there_is_no_sweep_is_refused_in_one_line(preset, tmp_path, capsys):
    for out, missing in ((tmp_path / "nothing", "no config.yaml or grid.json"), (tmp_path / "a-run", "no grid.json")):
        if out.name == "a-run":  # a `jaxphase train` run directory: a config, no grid
            out.mkdir()
            (out / "config.yaml").write_text(yaml.safe_dump(TINY))
        assert main(["sweep", str(preset), *GRID, "--out", str(out), "--quiet", "--resume"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "holds no sweep to resume" in err and missing in err, err
    assert not (tmp_path / "nothing").exists() and os.listdir(tmp_path / "a-run") == ["config.yaml"]


def test_a_new_sweep_into_a_started_one_is_refused_and_points_to_resume(preset, straight, tmp_path, capsys):
    out = tmp_path / "sweep"
    shutil.copytree(straight, out)
    before = _snapshot(out)
    assert main(["sweep", str(preset), *GRID, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "already holds a sweep" in err and "--resume" in err, err
    assert _snapshot(out) == before
