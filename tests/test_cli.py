"""The `jaxphase` CLI: `play` prints a score and writes a video; bad input exits 2 with one named line."""

from __future__ import annotations

import subprocess
import sys

import imageio.v2 as imageio
import numpy as np
import pytest

from jaxphase.cli import main

BAD_CALLS = [
    (["play", "--steps", "0"], "--steps"),
    (["play", "--steps", "ten"], "--steps"),
    (["play", "--seed", "-1"], "--seed"),
    (["play", "--video", "match.avi"], "--video"),
    (["play", "--blue", "human"], "--blue"),
    (["play", "--eps", "1.5"], "--eps"),
    (["play", "--frame-skip", "0"], "--frame-skip"),
    (["bench", "env", "atari"], "domain"),
    (["bench", "env", "pyflags", "--batches", "0"], "--batches"),
    (["bench", "env", "fetch-slide", "--cpu-devices", "0"], "--cpu-devices"),
    (["bench", "env", "fetch-slide", "--backends", "mjx-2dev"], "--backends"),
    (["bench"], "bench"),
    (["fly"], "command"),
]


@pytest.mark.parametrize("argv,names", BAD_CALLS)
def test_bad_arguments_exit_2_with_one_line(argv, names, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and names in err and "Traceback" not in err


def test_play_prints_score_and_writes_a_video(tmp_path, capsys):
    video = tmp_path / "match.gif"
    assert main(["play", "--steps", "240", "--seed", "3", "--video", str(video), "--frame-skip", "8"]) == 0
    out = capsys.readouterr().out
    assert "score" in out and str(video) in out
    frames = np.asarray(imageio.mimread(video))
    # 240 steps / 8 = 30 frames; the GIF writer merges identical consecutive frames (both tanks dead).
    assert 10 <= frames.shape[0] <= 30 and frames.shape[-1] in (3, 4)
    assert frames[..., :3].std() > 0  # not a blank picture


def test_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "jaxphase.cli", "play", "--steps", "0"], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1


def test_bench_fetch_json_is_one_object_with_the_issue_keys(capsys):
    import json

    argv = ["bench", "env", "fetch-pick-and-place", "--backends", "mujoco", "--batches", "2", "4", "--steps", "2",
            "--repeats", "1", "--reference-steps", "20", "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)  # stdout is the JSON alone (no import notices)
    for key in ("jax_steps_per_s", "mjx_steps_per_s", "mujoco_steps_per_s", "reference_steps_per_s", "ratio",
                "compile_s"):
        assert key in result
    assert [r["batch"] for r in result["rows"]] == [2, 4] and result["mjx_steps_per_s"] is None
    assert result["jax_steps_per_s"] == max(r["steps_per_s"] for r in result["rows"]) > 0
    assert result["ratio"] == result["jax_steps_per_s"] / result["reference_steps_per_s"]
