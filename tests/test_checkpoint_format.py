"""Checkpoint format (issue 41, item 5): each checkpoint records its format version and the state's tree
structure; a structure that differs is one line naming the first differing leaf and the version that wrote it
(exit 2 through `jaxphase train --resume`, `--init-from` and `jaxphase eval`), never a silent fall back; a
version-1 checkpoint of the Fetch metric rename (`success` -> `step_success` + `final_success`) is migrated on
restore with a one-line note."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp
import pytest

from jaxphase.checkpoint import (FORMAT_VERSION, RECORD_KEY, CheckpointFormatError, Checkpoints, KeyPath,
                                 leaves_by_path, structure_of)
from jaxphase.cli import main
from jaxphase.config import config_from_dict

TINY = {  # one chunk of one PPO iteration on pyflags-reach: 8 envs x 16 steps, one seed
    "env": {"name": "pyflags-reach", "horizon": 48},
    "network": {"hidden": [8], "shared": True},
    "ppo": {"total_steps": 8 * 16, "num_envs": 8, "unroll_length": 16, "num_minibatches": 2, "update_epochs": 1},
    "run": {"seeds": 1, "chunk_iterations": 1, "checkpoint_every": 1, "keep_checkpoints": 5},
}


def _state(rename: bool = False) -> dict:
    """A small tree shaped as a train state: parameters, an optimiser tuple, an env state with the Fetch env's
    metrics (as written before the rename with `rename`) and episode statistics that also hold a `success`."""
    rng = np.random.default_rng(0)
    success = (rng.random((1, 4)) < 0.5).astype(np.float32)
    metrics = {"success": success} if rename else {"final_success": np.zeros((1, 4), np.float32),
                                                   "step_success": success}
    sums = {"length": np.full((1, 4), 3.0, np.float32),
            **({"success": 2 * success} if rename else {"final_success": np.zeros((1, 4), np.float32),
                                                         "step_success": 2 * success})}
    return {"params": {"dense": {"kernel": rng.normal(size=(1, 2, 3)).astype(np.float32),
                                 "bias": np.zeros((1, 3), np.float32)}},
            "opt_state": (np.full((1,), 4, np.int32), {"mu": np.ones((1, 3), np.float32)}),
            "env_state": {"metrics": metrics,
                          "info": {"episode_metrics": sums, "truncation": np.zeros((1, 4), np.float32)}},
            "episodes": {"success": np.full((1, 4), 0.25, np.float32)}}


def _nested(flat: dict[KeyPath, Any]) -> dict:
    """{key path: leaf} -> nested dicts (the same key paths as orbax writes them)."""
    out: dict = {}
    for path, leaf in flat.items():
        node = out
        for k in path[:-1]:
            node = node.setdefault(k, {})
        node[path[-1]] = leaf
    return out


def _save_version_1(directory: Path, step: int, tree: Any) -> None:
    """A checkpoint as jaxphase wrote it before the format record (orbax alone, no custom metadata)."""
    ckpts = Checkpoints(directory)
    ckpts.manager.save(step, args=ocp.args.StandardSave(tree), force=True)
    ckpts.manager.wait_until_finished()
    ckpts.close()


def _assert_trees_equal(a: Any, b: Any) -> None:
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_a_checkpoint_records_its_format_version_and_structure(tmp_path):
    state = _state()
    ckpts = Checkpoints(tmp_path)
    ckpts.save(3, state)
    version, recorded = ckpts.format_of(3)
    assert version == FORMAT_VERSION == 2 and recorded == structure_of(state)
    assert recorded[("env_state", "metrics", "step_success")] == ((1, 4), "float32")
    assert recorded[("opt_state", "0")] == ((1,), "int32")
    step, restored = ckpts.restore_latest(state)
    assert step == 3
    _assert_trees_equal(restored, state)
    ckpts.close()
    # Inside the step's own directory (orbax's step metadata, written before the rename), as JSON.
    meta = json.loads((tmp_path / "3" / "_CHECKPOINT_METADATA").read_text())
    record = meta["custom_metadata"][RECORD_KEY]
    assert record["version"] == 2
    assert {"path": ["params", "dense", "kernel"], "shape": [1, 2, 3], "dtype": "float32"} in record["leaves"]


def _changed(kind: str) -> dict:
    flat = leaves_by_path(_state())
    if kind == "extra":
        flat[("env_state", "metrics", "goal_distance")] = np.zeros((1, 4), np.float32)
    elif kind == "missing":
        del flat[("params", "dense", "bias")]
    elif kind == "shape":
        flat[("params", "dense", "kernel")] = np.zeros((1, 2, 5), np.float32)
    else:
        flat[("opt_state", "0")] = np.zeros((1,), np.int64)
    return _nested(flat)


@pytest.mark.parametrize("kind, phrase", [
    ("extra", "env_state.metrics.goal_distance is extra in the checkpoint"),
    ("missing", "params.dense.bias is missing from the checkpoint"),
    ("shape", "params.dense.kernel has shape (1, 2, 5) in the checkpoint, (1, 2, 3) expected"),
    ("dtype", "opt_state.0 has dtype int64 in the checkpoint, int32 expected"),
])
def test_a_changed_structure_is_one_line_naming_the_leaf_and_the_version(tmp_path, kind, phrase):
    ckpts = Checkpoints(tmp_path)
    ckpts.save(1, _state())
    ckpts.save(2, _changed(kind))  # the newest; an older one of the expected structure is there too
    warnings = []
    with pytest.raises(CheckpointFormatError) as err:
        ckpts.restore_latest(_state(), warn=warnings.append)
    ckpts.close()
    msg = str(err.value)
    assert "\n" not in msg and phrase in msg and "checkpoint 2" in msg and "(format version 2)" in msg, msg
    assert warnings == []  # no silent fall back to checkpoint 1


def test_a_version_1_checkpoint_restores_and_says_when_no_migration_covers_a_difference(tmp_path):
    _save_version_1(tmp_path, 1, _state())
    ckpts = Checkpoints(tmp_path)
    assert ckpts.format_of(1) == (1, None)
    warnings = []
    _assert_trees_equal(ckpts.restore(1, _state(), warn=warnings.append), _state())
    assert warnings == []  # the same structure: nothing to migrate, nothing said
    ckpts.close()
    _save_version_1(tmp_path, 2, _changed("shape"))
    with pytest.raises(CheckpointFormatError) as err:
        Checkpoints(tmp_path).restore_latest(_state())
    msg = str(err.value)
    assert "\n" not in msg and "params.dense.kernel has shape" in msg and "(format version 1)" in msg
    assert "no migration from format version 1 covers it" in msg


def test_the_fetch_metric_rename_is_migrated_from_version_1(tmp_path):
    old, new = _state(rename=True), _state()
    _save_version_1(tmp_path, 5, old)
    warnings = []
    step, restored = Checkpoints(tmp_path).restore_latest(jax.eval_shape(lambda: new), warn=warnings.append)
    assert step == 5
    _assert_trees_equal(restored, new)  # success -> step_success, final_success 0, episodes.success as it was
    assert len(warnings) == 1 and "\n" not in warnings[0], warnings
    assert "format version 1, migrated on restore to version 2: the Fetch metric rename" in warnings[0]
    assert "env_state.metrics.success" in warnings[0] and "env_state.info.episode_metrics.success" in warnings[0]


def test_a_damaged_checkpoint_still_falls_back_to_the_previous_one(tmp_path):
    ckpts = Checkpoints(tmp_path)
    ckpts.save(1, _state())
    ckpts.save(2, _state())
    for f in (tmp_path / "2").rglob("*"):
        if f.is_file() and f.stat().st_size > 16:
            f.write_bytes(b"\0" * f.stat().st_size)
    warnings = []
    step, _ = Checkpoints(tmp_path).restore_latest(_state(), warn=warnings.append)
    assert step == 1 and len(warnings) == 1 and "cannot be restored" in warnings[0]
    ckpts.close()


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    """A run directory (config.yaml, checkpoints/) of a one-iteration pyflags-reach run whose checkpoint has
    one leaf more than the train state its config builds (nothing trained: the fresh state, saved)."""
    import yaml

    from jaxphase.config import config_to_dict
    from jaxphase.runs import make_trainer, seed_keys

    out = tmp_path_factory.mktemp("format") / "run"
    out.mkdir()
    cfg = config_from_dict(TINY)
    (out / "config.yaml").write_text(yaml.safe_dump(config_to_dict(cfg), sort_keys=False))
    like = jax.eval_shape(make_trainer(cfg).init_seeds, seed_keys(0, cfg.run.seeds))
    flat = {path: np.zeros(x.shape, x.dtype) for path, x in leaves_by_path(like).items()}
    flat[("added_later",)] = np.zeros((1,), np.float32)
    ckpts = Checkpoints(out / "checkpoints")
    ckpts.save(1, _nested(flat))
    ckpts.close()
    return out


def _one_error_line(capsys) -> str:
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    mine = [line for line in lines if "does not fit" in line]
    assert len(mine) == 1 and mine[0].startswith("jaxphase: error: "), lines
    assert "added_later is extra in the checkpoint" in mine[0] and "(format version 2)" in mine[0]
    return mine[0]


def test_the_cli_exits_2_with_one_line_on_a_changed_structure(tiny_run, tmp_path, capsys):
    run = tmp_path / "run"
    shutil.copytree(tiny_run, run)
    config = str(run / "config.yaml")
    assert main(["train", config, "--out", str(run), "--resume", "--quiet"]) == 2
    assert _one_error_line(capsys).startswith("jaxphase: error: --resume: checkpoint 1 in ")
    assert main(["eval", str(run), "--episodes", "1"]) == 2
    _one_error_line(capsys)
    assert main(["train", config, "--out", str(tmp_path / "next"), "--init-from", str(run), "--quiet"]) == 2
    assert f"--init-from {str(run)!r}: checkpoint 1" in _one_error_line(capsys)


def test_a_fetch_checkpoint_from_before_the_rename_restores_into_todays_trainer(tmp_path):
    """The real case: the leaves of Fetch PPO's train state as the code before the rename built them
    (recorded from commit 44e8e6c's parent), saved as version 1, restore into today's trainer's state."""
    from jaxphase.config import load_config
    from jaxphase.runs import make_trainer, seed_keys

    recorded = json.loads((Path(__file__).parent / "checkpoint_formats" / "fetch_ppo_before_rename.json").read_text())
    cfg = load_config(recorded["preset"], recorded["overrides"])
    like = jax.eval_shape(make_trainer(cfg).init_seeds, seed_keys(0, cfg.run.seeds))
    rng = np.random.default_rng(1)
    old = {tuple(path): rng.random(shape).astype(dtype) for path, shape, dtype in recorded["leaves"]}
    _save_version_1(tmp_path, 7, _nested(old))
    warnings = []
    step, state = Checkpoints(tmp_path).restore_latest(like, warn=warnings.append)
    assert step == 7 and len(warnings) == 1 and "the Fetch metric rename" in warnings[0]
    new = leaves_by_path(state)
    for prefix in (("env_state", "metrics"), ("env_state", "info", "episode_metrics")):
        np.testing.assert_array_equal(new[prefix + ("step_success",)], old[prefix + ("success",)])
        assert not new[prefix + ("final_success",)].any()
    np.testing.assert_array_equal(new[("episodes", "success")], old[("episodes", "success")])
    assert sum(1 for p in new if p in old) == len(old) - 2  # every other leaf kept its name
