"""The trainer on a device mesh and over processes (issue 24), each run in a child process whose CPU is split
into host devices (`--devices N` sets --xla_force_host_platform_device_count=N before JAX starts):

- seeds over 4 devices: the metrics and parameters of 1 device, to float32 rounding (why not bit for bit:
  in the first test), and bit for bit with `run.seed_batching: map`;
- 4 seeds over 8 devices (each seed's envs split in 2, gradients reduced across devices): within tolerance;
- a checkpoint written on 4 devices resumes on 1;
- two processes on localhost (`jax.distributed`, 2 devices each) train one run together and match the
  one-process run; process 0 alone writes the files.
"""

from __future__ import annotations

import csv
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest
import yaml

from jaxphase.checkpoint import Checkpoints
from jaxphase.config import config_from_dict
from jaxphase.onpolicy.train import make_train

TINY = {
    "env": {"name": "pyflags-reach", "horizon": 48},
    "network": {"hidden": [16], "shared": True},
    "ppo": {"total_steps": 6 * 16 * 8, "num_envs": 8, "unroll_length": 16, "num_minibatches": 2, "update_epochs": 2},
    "run": {"seeds": 4, "chunk_iterations": 2, "checkpoint_every": 1, "keep_checkpoints": 5},
}
CFG = config_from_dict(TINY)  # 6 iterations = 3 chunks, a checkpoint after each
TIMING = ("wall_s",)


KEPT_JAX = ("JAX_COMPILATION_CACHE_DIR", "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS")  # the suite's cache


def _child_env(extra: dict | None = None, drop: tuple[str, ...] = ()) -> dict:
    """No JAX settings of this process's (a coordinator, a process count), except its compilation cache; its
    XLA flags (the suite's fast compile) less the device count, which comes from --devices or `extra`, and
    less the flags named in `drop`."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "SLURM_")) or k in KEPT_JAX}
    drop = ("--xla_force_host_platform_device_count", *drop)
    flags = [f for f in env.get("XLA_FLAGS", "").split() if not f.startswith(drop)]
    extra = dict(extra or {})
    env["XLA_FLAGS"] = " ".join(flags + extra.pop("XLA_FLAGS", "").split())
    env.update(extra)
    return env


def _cmd(cfg_file: Path, out: Path, *args: str, quiet: bool = True) -> list[str]:
    return [sys.executable, "-m", "jaxphase.cli", "train", str(cfg_file), "--out", str(out), *(["--quiet"] * quiet), *args]


def _train(cfg_file: Path, out: Path, *args: str, env: dict | None = None, quiet: bool = True,
           drop: tuple[str, ...] = ()) -> subprocess.CompletedProcess:
    done = subprocess.run(_cmd(cfg_file, out, *args, quiet=quiet), capture_output=True, text=True, timeout=600,
                          env=_child_env(env, drop))
    assert done.returncode == 0, done.stderr[-3000:]
    return done


def _rows(out: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader((out / "metrics.csv").open())]


def _params(out: Path):
    like = jax.eval_shape(make_train(CFG).init_seeds, jax.random.split(jax.random.PRNGKey(0), CFG.run.seeds))
    step, state = Checkpoints(out / "checkpoints").restore_latest(like)
    return step, [np.asarray(x) for x in jax.tree.leaves(state.params)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("scale_out")
    cfg_file = root / "tiny.yaml"
    cfg_file.write_text(yaml.safe_dump(TINY))
    one = _train(cfg_file, root / "one", "--devices", "1")
    four = _train(cfg_file, root / "four", "--devices", "4")
    eight = _train(cfg_file, root / "eight", "--devices", "8")
    return {"file": cfg_file, "root": root, "one": root / "one", "four": root / "four", "eight": root / "eight",
            "stderr": {"one": one.stderr, "four": four.stderr, "eight": eight.stderr}}


EXACT = ("iteration", "env_steps", "seed", "episodes")


def _assert_close(rows_a: list[dict], rows_b: list[dict], rtol: float, atol: float) -> None:
    """The same rows; counters exactly, every metric within tolerance (NaN where the other is NaN)."""
    assert len(rows_a) == len(rows_b)
    for ra, rb in zip(rows_a, rows_b):
        assert {k: ra[k] for k in EXACT} == {k: rb[k] for k in EXACT}
        for key in ra:
            if key not in EXACT and ra[key] != "":
                np.testing.assert_allclose(float(rb[key]), float(ra[key]), rtol=rtol, atol=atol,
                                           err_msg=f"{key} at seed {ra['seed']}, iteration {ra['iteration']}")


def _assert_params_close(a: Path, b: Path, rtol: float, atol: float) -> None:
    (sa, pa), (sb, pb) = _params(a), _params(b)
    assert sa == sb
    for x, y in zip(pa, pb):
        np.testing.assert_allclose(y, x, rtol=rtol, atol=atol)


def test_seeds_over_4_devices_match_1_device(runs):
    # Every device runs whole seeds: the same rollouts and updates. Not bit for bit: XLA:CPU compiles the
    # per-device program for 1 seed instead of 4, and its reductions (batch means) take another order; the
    # gaps stay at float32 rounding (measured: |loss| 5e-8, |grad_norm| 2e-7 after 6 iterations).
    _assert_close(_rows(runs["one"]), _rows(runs["four"]), rtol=1e-5, atol=1e-6)
    _assert_params_close(runs["one"], runs["four"], rtol=1e-5, atol=1e-6)


def test_seeds_one_at_a_time_are_bit_identical_on_1_and_4_devices(runs, tmp_path):
    # run.seed_batching: map: each seed runs alone in the same compiled one-seed program, on whichever device
    # holds it, so the count a device holds never reaches XLA's compilation. Both runs compile without the suite's
    # FAST_COMPILE preset: under it the two programs round apart (seen 2026-12-25, fourth session); without it
    # they were equal bit for bit at -O0 (the suite's flags before) and at full optimisation (the suite's before that).
    one, four = tmp_path / "map_one", tmp_path / "map_four"
    preset = ("--xla_cpu_opt_preset",)
    _train(runs["file"], one, "--devices", "1", "--set", "run.seed_batching=map", drop=preset)
    done = _train(runs["file"], four, "--devices", "4", "--set", "run.seed_batching=map", quiet=False, drop=preset)
    assert "4 cpu device(s): seeds split 4 way(s)" in done.stderr  # really 4 devices, not 1 again
    assert _rows(one) == _rows(four)
    (sa, pa), (sb, pb) = _params(one), _params(four)
    assert sa == sb
    for x, y in zip(pa, pb):
        np.testing.assert_array_equal(x, y)
    _assert_close(_rows(runs["one"]), _rows(one), rtol=1e-5, atol=1e-6)  # and vmap's result to rounding


def test_envs_split_over_devices_match_within_float_tolerance(runs):
    # 4 seeds on 8 devices: each seed's 8 envs over 2 devices, its gradient reduced across them by XLA
    _assert_close(_rows(runs["one"]), _rows(runs["eight"]), rtol=1e-4, atol=1e-5)
    _assert_params_close(runs["one"], runs["eight"], rtol=1e-4, atol=1e-5)


def test_a_checkpoint_written_on_4_devices_resumes_on_1(runs, tmp_path):
    out = tmp_path / "resumed"
    shutil.copytree(runs["four"], out)
    shutil.rmtree(out / "checkpoints" / "3")  # as if killed after chunk 2
    done = _train(runs["file"], out, "--devices", "1", "--resume")
    assert "resumed from checkpoint 2" in done.stderr
    rows, rows4 = _rows(out), _rows(runs["four"])
    assert rows[:16] == rows4[:16]  # the chunks before the cut, as written
    _assert_close(rows4, rows, rtol=1e-5, atol=1e-6)  # the last chunk, now on 1 device
    _assert_params_close(runs["four"], out, rtol=1e-5, atol=1e-6)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_train_one_run_equal_to_one_process(runs, tmp_path):
    out = tmp_path / "hosts"
    port = _free_port()
    procs = []
    for pid in range(2):
        env = {"XLA_FLAGS": "--xla_force_host_platform_device_count=2", "JAX_COORDINATOR_ADDRESS": f"127.0.0.1:{port}",
               "JAX_NUM_PROCESSES": "2", "JAX_PROCESS_ID": str(pid)}
        procs.append(subprocess.Popen(_cmd(runs["file"], out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, env=_child_env(env)))
    outputs = []
    for p in procs:
        try:
            stdout, stderr = p.communicate(timeout=600)
        finally:
            for q in procs:
                if q.poll() is None:
                    q.kill()
        outputs.append((p.returncode, stdout, stderr))
    for code, stdout, stderr in outputs:
        assert code == 0, stderr[-3000:]
    assert "process 1 of 2: done" in outputs[1][1]
    assert "trained" in outputs[0][1]
    # 2 processes x 2 devices: the 4-device mesh of one process, to float32 rounding (as 4 devices against 1)
    _assert_close(_rows(runs["one"]), _rows(out), rtol=1e-5, atol=1e-6)
    _assert_params_close(runs["one"], out, rtol=1e-5, atol=1e-6)
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in runs["four"].iterdir())


def test_devices_that_do_not_fit_exit_2_in_one_line(runs, tmp_path):
    for args, needle in ((["--devices", "3"], "run.devices=3 does not fit"),
                         (["--set", "run.devices=4"], "run.devices=4 is out of range")):
        done = subprocess.run(_cmd(runs["file"], tmp_path / "bad", *args), capture_output=True, text=True,
                              timeout=300, env=_child_env())
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], done.stderr


def test_device_layout_puts_seeds_first_then_splits_envs():
    from jaxphase.config import ConfigError
    from jaxphase.sharding import resolve_devices

    def layout(devices, seeds=4, available=8, **extra):
        raw = {**TINY, "run": {**TINY["run"], "seeds": seeds, "devices": devices}, **extra}
        return resolve_devices(config_from_dict(raw), available=available)

    assert layout(4) == (4, 1) and layout(2) == (2, 1) and layout(1) == (1, 1)
    assert layout(8) == (4, 2)  # the run of test_envs_split_...: each seed's 8 envs over 2 devices
    assert layout(8, seeds=1) == (1, 8) and layout(6, seeds=3) == (3, 2)
    # auto: the largest device count that fits (3 seeds on 4 devices: every seed's 8 envs over 4, unless 4
    # does not divide them, then 3 devices with a seed each)
    assert layout(0) == (4, 2) and layout(0, seeds=3, available=4) == (1, 4)
    assert layout(0, seeds=3, available=4, ppo={**TINY["ppo"], "num_envs": 6, "num_minibatches": 2}) == (3, 1)
    with pytest.raises(ConfigError, match=r"run.devices=3 does not fit.*allowed values here: 0 \(auto\), 1, 2, 4, 8"):
        layout(3)
    fetch = {"env": {"name": "fetch-pick-and-place"}}
    assert layout(0, **fetch) == (1, 1)
    with pytest.raises(ConfigError, match="already splits its env batch"):
        layout(2, **fetch)
    # seed_batching map keeps each seed on one device: auto stops at the seeds, an env split is refused
    def whole(devices, seeds=4):
        raw = {**TINY, "run": {**TINY["run"], "seeds": seeds, "devices": devices, "seed_batching": "map"}}
        return resolve_devices(config_from_dict(raw), available=8)

    assert whole(0) == (4, 1) and whole(2) == (2, 1) and whole(0, seeds=3) == (3, 1)
    with pytest.raises(ConfigError, match=r"run.devices=8 does not fit: run.seed_batching='map' splits only the seeds"):
        whole(8)
