"""The `jaxphase` CLI: `play` prints a score and writes a video; bad input exits 2 with one named line; a flag
that does not apply is an error; the spellings of earlier releases work with one deprecation line."""

from __future__ import annotations

import subprocess
import sys

import imageio.v2 as imageio
import numpy as np
import pytest

from jaxphase.cli import main

BAD_CALLS = [
    (["play", "--horizon", "0"], "--horizon"),
    (["play", "--horizon", "ten"], "--horizon"),
    (["play", "--steps", "0"], "--steps"),  # the deprecated alias of --horizon: its own name in the error
    (["play", "--seed", "-1"], "--seed"),
    (["play", "--video", "match.avi"], "--video"),
    (["play", "--blue", "human"], "--blue"),
    (["play", "--eps", "1.5"], "--eps"),
    (["play", "--frame-skip", "0"], "--frame-skip"),
    (["bench", "env", "atari"], "domain"),
    (["bench", "env", "pyflags", "--batches", "0"], "--batches"),
    (["bench", "env", "fetch-slide", "--cpu-devices", "0"], "--cpu-devices"),
    (["bench", "env", "fetch-slide", "--backends", "mjx-2dev"], "--backends"),
    (["bench", "ppo", "--env", "atari"], "--env"),
    (["bench", "env", "pyflags", "--scan-steps", "0"], "--scan-steps"),
    (["bench"], "bench"),
    (["fly"], "command"),
    # reproduce: a flag the experiment does not take, or a scale it lacks (refused before anything is loaded)
    (["reproduce", "pyflags-temporal", "--env", "fetch-slide"], "--env"),
    (["reproduce", "pyflags-temporal", "--steps", "3072"], "--steps"),
    (["reproduce", "fetch-temporal", "--rows", "PPO"], "--rows"),
    (["reproduce", "fetch-temporal", "--scale", "paper"], "--scale paper: fetch-temporal allows cpu, smoke"),
    (["reproduce", "fetch-reward", "--scale", "demo"], "--scale demo: fetch-reward allows cpu, paper, smoke"),
    (["reproduce", "fetch-reward", "--env", "atari"], "--env"),
]


@pytest.mark.parametrize("argv,names", BAD_CALLS)
def test_bad_arguments_exit_2_with_one_line(argv, names, capsys):
    try:
        code = main(argv)  # refused after parsing: returned
    except SystemExit as exc:  # refused by argparse
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and names in err and "Traceback" not in err


def test_play_prints_score_and_writes_a_video(tmp_path, capsys):
    video = tmp_path / "match.gif"
    assert main(["play", "--horizon", "240", "--seed", "3", "--video", str(video), "--frame-skip", "8"]) == 0
    out = capsys.readouterr().out
    assert "score" in out and str(video) in out
    frames = np.asarray(imageio.mimread(video))
    # 240 steps / 8 = 30 frames; the GIF writer merges identical consecutive frames (both tanks dead).
    assert 10 <= frames.shape[0] <= 30 and frames.shape[-1] in (3, 4)
    assert frames[..., :3].std() > 0  # not a blank picture


def test_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "jaxphase.cli", "play", "--horizon", "0"], capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1


def test_bench_fetch_json_is_one_object_with_the_issue_keys(capsys):
    import json

    argv = ["bench", "env", "fetch-pick-and-place", "--backends", "mujoco", "--batches", "2", "4", "--scan-steps", "2",
            "--repeats", "1", "--reference-steps", "20", "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)  # stdout is the JSON alone (no import notices)
    for key in ("jax_steps_per_s", "mjx_steps_per_s", "mujoco_steps_per_s", "reference_steps_per_s", "ratio",
                "compile_s"):
        assert key in result
    assert [r["batch"] for r in result["rows"]] == [2, 4] and result["mjx_steps_per_s"] is None
    assert result["jax_steps_per_s"] == max(r["steps_per_s"] for r in result["rows"]) > 0
    assert result["ratio"] == result["jax_steps_per_s"] / result["reference_steps_per_s"]


def test_version_prints_the_package_version(capsys):
    import jaxphase

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out == f"jaxphase {jaxphase.__version__}\n"


# (argv of an earlier release, the parsed field, its value today, the new spelling the line names)
DEPRECATED = [
    (["play", "--steps", "16"], "horizon", 16, "--horizon"),
    (["bench", "env", "pyflags", "--steps", "5"], "scan_steps", 5, "--scan-steps"),
    (["bench", "ppo", "--task", "pyflags-reach"], "env", "pyflags-reach", "--env"),  # deprecated alias
    (["bench", "sweep", "--config", "configs/pyflags/ppo.yaml"], "config_flag", "configs/pyflags/ppo.yaml", "positional"),
    (["reproduce", "fetch-reward", "--env", "pick-and-place"], "env", "fetch-pick-and-place", "fetch-pick-and-place"),
    (["reproduce", "fetch-temporal", "--env", "slide"], "env", "fetch-slide", "--env fetch-slide"),  # deprecated
]


@pytest.mark.parametrize("argv,field,value,instead", DEPRECATED)
def test_old_spellings_still_parse_with_one_deprecation_line(argv, field, value, instead, capsys):
    from jaxphase.cli import build_parser

    args = build_parser().parse_args(argv)
    assert getattr(args, field) == value
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "deprecated" in err and instead in err


def test_new_spellings_parse_without_a_line(capsys):
    from jaxphase.cli import BENCH_SWEEP_PRESET, build_parser

    parse = build_parser().parse_args
    assert parse(["play", "--horizon", "16"]).horizon == 16
    assert parse(["bench", "ppo", "--env", "pyflags"]).env == "pyflags"
    assert parse(["bench", "sweep", "configs/pyflags/ppo.yaml"]).config == "configs/pyflags/ppo.yaml"
    assert parse(["bench", "sweep"]).config is None and BENCH_SWEEP_PRESET == "configs/pyflags/temporal_cpu.yaml"
    assert parse(["reproduce", "fetch-reward", "--env", "fetch-slide"]).env == "fetch-slide"
    assert parse(["reproduce", "pyflags-temporal"]).env is None  # so that a given --env can be refused
    assert capsys.readouterr().err == ""


def test_bench_sweep_refuses_the_preset_given_twice(capsys):
    assert main(["bench", "sweep", "configs/pyflags/ppo.yaml", "--config", "configs/pyflags/ppo.yaml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "deprecated" in err[0] and len(err) == 2 and "--config" in err[1] and "positional" in err[1]


def test_old_row_names_are_renamed_with_a_line(capsys):
    from jaxphase.cli import _reproduce_rows

    assert _reproduce_rows("HER+demos, PPO") == ("HER + demos", "PPO")  # deprecated row name
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'HER + demos'" in err
    assert _reproduce_rows("TP V1,,PPO") == ("TP V1", "PPO") and _reproduce_rows(None) is None


def test_eval_of_a_run_whose_demonstrations_file_is_broken_exits_2_with_one_line(tmp_path, capsys):
    """A ConfigError raised while the trainer is built (here: the run's demo file is not a demonstrations file)
    is one line and exit 2, as the config's own errors are."""
    import yaml

    from jaxphase.config import config_to_dict, load_config

    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not an npz")
    cfg = load_config("pyflags/reward_cpu.yaml", [f"reward.demo_file={bad}"])
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config_to_dict(cfg)))
    assert main(["eval", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "not a demonstrations file" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
