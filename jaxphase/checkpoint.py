"""Checkpoints with orbax: one directory per chunk index, written atomically, restored from the newest valid.

Orbax writes a checkpoint into a temporary directory and renames it when complete, so a process killed
mid-write leaves no directory that `all_steps()` lists. If the newest listed checkpoint still fails to
restore (e.g. a damaged file), `restore_latest` falls back to the previous one and says so.

The format record: every checkpoint carries its format version (`FORMAT_VERSION`) and the train state's tree
structure (each leaf's key path, shape and dtype) in orbax's step metadata (`<step>/_CHECKPOINT_METADATA`,
under `custom_metadata["jaxphase_format"]`). Orbax writes that file into the temporary directory before the
rename, so a checkpoint and its record appear together or not at all. A checkpoint without a record is
version 1 (written before the record existed). Restoring compares the checkpoint's structure with the state
expected now: a difference raises `CheckpointFormatError` (one line: the first differing leaf, how it
differs, the version that wrote it), never a silent fall back to an older checkpoint, since all checkpoints of
a run share one structure. An older version is first migrated forward where `MIGRATIONS` covers it.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any, Callable

import jax
import numpy as np
import orbax.checkpoint as ocp

from jaxphase.config import ConfigError

logging.getLogger("absl").setLevel(logging.ERROR)

FORMAT_VERSION = 2  # 1: no record (checkpoints written before 2026-12-22)
RECORD_KEY = "jaxphase_format"

KeyPath = tuple[str, ...]
Structure = dict[KeyPath, tuple[tuple[int, ...], str]]  # key path -> (shape, dtype name), in tree order


class CheckpointFormatError(ConfigError):
    """A checkpoint's tree structure differs from the state expected now, or its format is newer than this
    release reads (one line; a ConfigError, so the CLI prints it and exits 2)."""


def _stderr(msg: str) -> None:
    print(msg, file=sys.stderr)


def _key_name(entry: Any) -> str:
    """One key of a JAX key path as orbax names it on disk (a field, dict key or sequence index, as text)."""
    if isinstance(entry, jax.tree_util.GetAttrKey):
        return entry.name
    if isinstance(entry, jax.tree_util.DictKey):
        return str(entry.key)
    if isinstance(entry, jax.tree_util.SequenceKey):
        return str(entry.idx)
    if isinstance(entry, jax.tree_util.FlattenedIndexKey):
        return str(entry.key)
    return str(entry)


def leaves_by_path(tree: Any) -> dict[KeyPath, Any]:
    """{key path: leaf} of a pytree, in its flattening order (None leaves, orbax's empty nodes, dropped)."""
    flat, _ = jax.tree_util.tree_flatten_with_path(tree)
    return {tuple(_key_name(k) for k in path): leaf for path, leaf in flat if leaf is not None}


def _dtype_name(x: Any) -> str:
    return str(np.dtype(x.dtype)) if hasattr(x, "dtype") else str(np.asarray(x).dtype)


def structure_of(tree: Any) -> Structure:
    """Each leaf's key path with its shape and dtype name (arrays, or `jax.eval_shape`'s shapes)."""
    return {path: (tuple(int(d) for d in np.shape(x)), _dtype_name(x)) for path, x in leaves_by_path(tree).items()}


def show(path: KeyPath) -> str:
    """A key path as the error lines write it: `env_state.metrics.step_success`."""
    return ".".join(path) or "<root>"


def differences(saved: Structure, expected: Structure) -> list[str]:
    """How `saved` (a checkpoint's structure) differs from `expected`, one phrase per leaf: the expected
    leaves in tree order (missing, shape, dtype), then the checkpoint's extra leaves."""
    out = []
    for path, (shape, dtype) in expected.items():
        if path not in saved:
            out.append(f"{show(path)} is missing from the checkpoint")
        elif saved[path][0] != shape:
            out.append(f"{show(path)} has shape {saved[path][0]} in the checkpoint, {shape} expected")
        elif saved[path][1] != dtype:
            out.append(f"{show(path)} has dtype {saved[path][1]} in the checkpoint, {dtype} expected")
    out += [f"{show(path)} is extra in the checkpoint"
            for path in saved if path not in expected]
    return out


def format_record(state: Any) -> dict:
    """The JSON record saved with a checkpoint of `state`: {"version", "leaves": [{"path", "shape", "dtype"}]}."""
    return {"version": FORMAT_VERSION,
            "leaves": [{"path": list(path), "shape": list(shape), "dtype": dtype}
                       for path, (shape, dtype) in structure_of(state).items()]}


def _structure_from_record(record: dict) -> Structure:
    return {tuple(leaf["path"]): (tuple(int(d) for d in leaf["shape"]), str(leaf["dtype"]))
            for leaf in record["leaves"]}


# --- migrations: arrays of a version-v checkpoint by key path -> those of version v + 1 ------------------------

Arrays = dict[KeyPath, np.ndarray]
Migration = Callable[[Arrays, Structure], tuple[Arrays, str]]


def _fetch_metric_rename(arrays: Arrays, expected: Structure) -> tuple[Arrays, str]:
    """Version 1 -> 2: the Fetch metric rename (commit 44e8e6c, 2026-12-17). The env state's per-step metric
    `success` became `step_success`, and `final_success` (the horizon step's success, 0 on every other step)
    was added, in `env_state.metrics` and in Brax's EpisodeWrapper sums `env_state.info.episode_metrics`.
    `success` is renamed where the state expected now has `step_success` beside it and no `success`, and
    `final_success` starts at 0: the env overwrites the per-step value on its next step before anything reads
    it, and the episode sum of `final_success` is 0 until the horizon step (then reset with the episode), so
    the migrated run continues as one that was never stopped. Other `success` leaves (e.g. the episode
    statistics `episodes.success`) are untouched. Returns the arrays and a note ("" when nothing applied)."""
    out, renamed, added = dict(arrays), [], []
    for path in arrays:
        new = path[:-1] + ("step_success",)
        if path[-1] != "success" or path in expected or new not in expected or new in arrays:
            continue
        out[new] = out.pop(path)
        renamed.append(path)
        final = path[:-1] + ("final_success",)
        if final in expected and final not in arrays:
            shape, dtype = expected[final]
            out[final] = np.zeros(shape, dtype)
            added.append(final)
    if not renamed:
        return arrays, ""
    note = (f"the Fetch metric rename ({', '.join(show(p) for p in renamed)} -> step_success"
            + (f"; {', '.join(show(p) for p in added)} added as 0" if added else "") + ")")
    return out, note


MIGRATIONS: dict[int, Migration] = {1: _fetch_metric_rename}  # from version v to v + 1


class Checkpoints:
    def __init__(self, directory: str | Path, keep: int = 3):
        self.directory = Path(directory).absolute()
        # Several processes (jaxphase.multihost): each has its own manager over only itself, so reading needs no
        # barrier with the others; process 0 alone saves (gathered NumPy, loadable on any device count).
        me = jax.process_index()
        multiprocessing = (ocp.options.MultiprocessingOptions(primary_host=me, active_processes={me})
                           if jax.process_count() > 1 else ocp.options.MultiprocessingOptions())
        options = ocp.CheckpointManagerOptions(max_to_keep=keep, enable_async_checkpointing=False, create=True,
                                               multiprocessing_options=multiprocessing)
        self.manager = ocp.CheckpointManager(self.directory, options=options)

    def save(self, step: int, state: Any) -> None:
        """Write checkpoint `step` of `state` with its format record (committed by the same rename)."""
        host = jax.device_get(state)
        self.manager.save(step, args=ocp.args.StandardSave(host), force=True,
                          custom_metadata={RECORD_KEY: format_record(host)})
        self.manager.wait_until_finished()

    def steps(self) -> list[int]:
        self.manager.reload()
        return sorted(self.manager.all_steps())

    def format_of(self, step: int) -> tuple[int, Structure | None]:
        """(format version, recorded structure) of checkpoint `step`; (1, None) where it has no record."""
        try:
            meta = self.manager.metadata(step)
        except Exception:
            if (self.directory / str(step) / "_CHECKPOINT_METADATA").exists():
                raise  # there but unreadable: a damaged checkpoint
            return 1, None  # an orbax that wrote no step metadata
        custom = getattr(meta, "custom_metadata", None) or {}
        record = custom.get(RECORD_KEY)
        if record is None:
            return 1, None
        return int(record["version"]), _structure_from_record(record)

    def restore_latest(self, like: Any, warn: Callable[[str], None] = _stderr) -> tuple[int, Any] | None:
        """(step, state) of the newest checkpoint that restores into the structure of `like` (arrays, or
        `jax.eval_shape`'s shapes: nothing needs to be computed or compiled to restore), or None. A damaged
        checkpoint falls back to the previous one; a structure that differs raises `CheckpointFormatError`."""
        for step in reversed(self.steps()):
            try:
                return step, self.restore(step, like, warn)
            except CheckpointFormatError:
                raise
            except Exception as err:  # a damaged checkpoint: fall back to the previous one
                warn(f"checkpoint {step} in {self.directory} cannot be restored ({type(err).__name__}); "
                     f"trying the previous one")
        return None

    def restore(self, step: int, like: Any, warn: Callable[[str], None] = _stderr) -> Any:
        """The state of checkpoint `step`, into the structure of `like` (as `restore_latest`). A checkpoint
        of an older format is migrated forward (one line through `warn` says how)."""
        expected = structure_of(like)
        version, recorded = self.format_of(step)
        if version > FORMAT_VERSION:
            raise CheckpointFormatError(f"checkpoint {step} in {self.directory} has format version {version}, newer "
                                        f"than this jaxphase reads (up to {FORMAT_VERSION}); restore it with a newer "
                                        f"jaxphase")
        if version == FORMAT_VERSION and recorded is not None:
            self._check(step, version, recorded, expected)
            dtype = lambda x: x.dtype if hasattr(x, "dtype") else np.asarray(x).dtype
            abstract = jax.tree.map(lambda x: np.zeros(np.shape(x), dtype(x)), like)
            return self.manager.restore(step, args=ocp.args.StandardRestore(abstract))
        # An older format: read the arrays as they were written, migrate them forward, then check.
        raw = self.manager.restore(step, args=ocp.args.StandardRestore())
        arrays = {path: np.asarray(x) for path, x in leaves_by_path(raw).items()}
        notes = []
        for v in range(version, FORMAT_VERSION):
            if v in MIGRATIONS:
                arrays, note = MIGRATIONS[v](arrays, expected)
                if note:
                    notes.append(note)
        self._check(step, version, {p: (tuple(x.shape), _dtype_name(x)) for p, x in arrays.items()}, expected)
        if notes:
            warn(f"checkpoint {step} in {self.directory}: format version {version}, migrated on restore to version "
                 f"{FORMAT_VERSION}: {'; '.join(notes)}")
        return jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(like), [arrays[p] for p in expected])

    def _check(self, step: int, version: int, saved: Structure, expected: Structure) -> None:
        """Raise the one-line CheckpointFormatError when `saved` differs from `expected`."""
        diffs = differences(saved, expected)
        if not diffs:
            return
        more = f" ({len(diffs)} leaves differ)" if len(diffs) > 1 else ""
        if version < FORMAT_VERSION:
            why = (f"no migration from format version {version} covers it; retrain, or restore with the jaxphase "
                   f"release that wrote it")
        else:
            why = "it was written for another train state (another jaxphase release, method, env or config)"
        raise CheckpointFormatError(f"checkpoint {step} in {self.directory} (format version {version}) does not fit "
                                    f"the state expected now: {diffs[0]}{more}; {why}")

    def close(self) -> None:
        self.manager.close()
