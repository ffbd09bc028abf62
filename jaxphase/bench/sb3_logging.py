"""Stable-Baselines3 models that log nowhere: with verbose=0 and no tensorboard_log, SB3's `learn()` still makes
an empty folder in the temp directory (`/tmp/SB3-<date>`) for every model. The benchmarks read SB3's numbers
from the model itself, so its logger gets no outputs and no folder."""

from __future__ import annotations

from typing import Any


def without_log_folder(model: Any) -> Any:
    """`model` with a logger of no outputs (SB3 keeps a logger set before `learn()`); returns `model`."""
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))
    return model
