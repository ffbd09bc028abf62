"""Checkpoints with orbax: one directory per chunk index, written atomically, restored from the newest valid.

Orbax writes a checkpoint into a temporary directory and renames it when complete, so a process killed
mid-write leaves no directory that `all_steps()` lists. If the newest listed checkpoint still fails to
restore (e.g. a damaged file), `restore_latest` falls back to the previous one and says so.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Callable

import jax
import numpy as np
import orbax.checkpoint as ocp

logging.getLogger("absl").setLevel(logging.ERROR)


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
        self.manager.save(step, args=ocp.args.StandardSave(jax.device_get(state)), force=True)
        self.manager.wait_until_finished()

    def steps(self) -> list[int]:
        self.manager.reload()
        return sorted(self.manager.all_steps())

    def restore_latest(self, like: Any, warn: Callable[[str], None] = print) -> tuple[int, Any] | None:
        """(step, state) of the newest checkpoint that restores into the structure of `like` (arrays, or
        `jax.eval_shape`'s shapes: nothing needs to be computed or compiled to restore), or None."""
        for step in reversed(self.steps()):
            try:
                return step, self.restore(step, like)
            except Exception as err:  # a damaged checkpoint: fall back to the previous one
                warn(f"checkpoint {step} in {self.directory} cannot be restored ({type(err).__name__}); "
                     f"trying the previous one")
        return None

    def restore(self, step: int, like: Any) -> Any:
        """The state of checkpoint `step`, into the structure of `like` (as `restore_latest`)."""
        dtype = lambda x: x.dtype if hasattr(x, "dtype") else np.asarray(x).dtype
        abstract = jax.tree.map(lambda x: np.zeros(np.shape(x), dtype(x)), like)
        return self.manager.restore(step, args=ocp.args.StandardRestore(abstract))

    def close(self) -> None:
        self.manager.close()
