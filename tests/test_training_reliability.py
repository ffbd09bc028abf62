"""Training reliability: bit-identical reruns, SIGKILL + resume equals a straight run, atomic checkpoints,
and a NaN loss that stops training with the last good checkpoint kept."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import jax
import numpy as np
import pytest
import yaml

from jaxphase.checkpoint import Checkpoints
from jaxphase.config import config_from_dict
from jaxphase.driver import TrainingDiverged, run_training
from jaxphase.onpolicy.train import make_train

TINY = {
    "env": {"name": "pyflags-reach", "horizon": 48},
    "network": {"hidden": [16], "shared": True},
    "ppo": {"total_steps": 8 * 16 * 8, "num_envs": 8, "unroll_length": 16, "num_minibatches": 2, "update_epochs": 2},
    "run": {"seeds": 2, "chunk_iterations": 2, "checkpoint_every": 1, "keep_checkpoints": 5},
}
CFG = config_from_dict(TINY)  # 8 iterations = 4 chunks, a checkpoint after each


def _rows(out: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader((out / "metrics.csv").open())]


def _final_params(out: Path):
    trainer = make_train(CFG)
    like = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), CFG.run.seeds))
    step, state = Checkpoints(out / "checkpoints").restore_latest(like)
    return step, jax.tree.leaves(state.params)


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    out = tmp_path_factory.mktemp("straight")
    run_training(CFG, out, show_progress=False)
    return out


def test_same_seed_same_config_is_bit_identical(straight, tmp_path):
    trainer = make_train(CFG)
    state = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), 2))
    chunk = jax.jit(jax.vmap(trainer.chunk))
    (a, ma), (b, mb) = chunk(state), chunk(state)
    for x, y in zip(jax.tree.leaves((a, ma)), jax.tree.leaves((b, mb))):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    # And the whole driver run again from scratch writes the same metrics and parameters.
    run_training(CFG, tmp_path / "again", show_progress=False)
    assert _rows(tmp_path / "again") == _rows(straight)
    for x, y in zip(_final_params(tmp_path / "again")[1], _final_params(straight)[1]):
        np.testing.assert_array_equal(x, y)


def test_sigkill_then_resume_equals_a_straight_run(straight, tmp_path):
    cfg_file = tmp_path / "tiny.yaml"
    cfg_file.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "jaxphase.cli", "train", str(cfg_file), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd + ["--set", "run.chunk_iterations=2"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 240
    while time.time() < deadline and not (out / "checkpoints" / "2").exists():
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    steps = Checkpoints(out / "checkpoints").steps()
    assert steps and max(steps) < 4, f"the run was not interrupted: {steps}"
    done = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "resumed from checkpoint" in done.stderr
    assert _rows(out) == _rows(straight)
    # wall_s adds the resumed process's time to the killed one's: never falls back at the checkpoint
    for s in ("0", "1"):
        wall = [float(r["wall_s"]) for r in csv.DictReader((out / "metrics.csv").open()) if r["seed"] == s]
        assert len(wall) > 2 and all(b >= a for a, b in zip(wall, wall[1:])), wall
    step_a, params_a = _final_params(out)
    step_b, params_b = _final_params(straight)
    assert step_a == step_b == 4
    for x, y in zip(params_a, params_b):
        np.testing.assert_array_equal(x, y)


def test_a_half_written_or_damaged_checkpoint_is_never_loaded(straight, tmp_path):
    ckpt_dir = tmp_path / "checkpoints"
    shutil.copytree(straight / "checkpoints", ckpt_dir)
    trainer = make_train(CFG)
    like = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), 2))
    # A write that died: orbax's temporary directory of a later step, half full.
    partial = ckpt_dir / "5.orbax-checkpoint-tmp-1234567890"
    shutil.copytree(ckpt_dir / "4", partial)
    for f in partial.rglob("*"):
        if f.is_file():
            f.write_bytes(f.read_bytes()[: max(1, f.stat().st_size // 3)])
    ckpts = Checkpoints(ckpt_dir)
    assert ckpts.steps() == [1, 2, 3, 4]
    step, _ = ckpts.restore_latest(like)
    assert step == 4
    # A finished checkpoint damaged afterwards: restoring falls back to the previous one.
    for f in (ckpt_dir / "4").rglob("*"):
        if f.is_file() and f.stat().st_size > 16:
            f.write_bytes(b"\0" * f.stat().st_size)
    warnings = []
    step, state = Checkpoints(ckpt_dir).restore_latest(like, warn=warnings.append)
    assert step == 3 and warnings and "cannot be restored" in warnings[0]


def test_nan_loss_stops_training_and_keeps_the_last_good_checkpoint(straight, tmp_path, monkeypatch):
    out = tmp_path / "nan"
    shutil.copytree(straight, out)
    before = Checkpoints(out / "checkpoints").steps()
    import jaxphase.ppo.algorithm as train_module  # where the PPO loss is looked up when make_train traces it

    real = train_module.ppo_loss

    def poisoned(*args, **kwargs):
        loss, metrics = real(*args, **kwargs)
        return loss * np.nan, {**metrics, "loss": loss * np.nan}

    monkeypatch.setattr(train_module, "ppo_loss", poisoned)
    longer = config_from_dict({**TINY, "ppo": {**TINY["ppo"], "total_steps": 2 * TINY["ppo"]["total_steps"]}})
    (out / "config.yaml").unlink()
    with pytest.raises(TrainingDiverged, match="not finite.*kept the last good checkpoint 4"):
        run_training(longer, out, resume=True, show_progress=False)
    assert Checkpoints(out / "checkpoints").steps() == before


def test_train_key_equals_the_chunked_driver_loop():
    """`make_train(cfg).train(key)` (one jittable program, PureJaxRL style) is the same computation as
    init + repeated chunks, which is what the driver runs between its logging and checkpoints."""
    trainer = make_train(CFG)
    key = jax.random.PRNGKey(3)
    whole, metrics = jax.jit(trainer.train)(key)
    state = jax.jit(trainer.init)(key)
    chunk = jax.jit(trainer.chunk)
    for _ in range(CFG.iterations // CFG.run.chunk_iterations):
        state, _ = chunk(state)
    assert int(whole.iteration) == int(state.iteration) == CFG.iterations
    assert metrics["loss"].shape == (CFG.iterations,)
    for x, y in zip(jax.tree.leaves(whole.params), jax.tree.leaves(state.params)):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-6, atol=1e-7)
