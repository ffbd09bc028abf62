"""Build the environment named in an `EnvConfig` (the only place that maps config names to env classes)."""

from __future__ import annotations

from envs.pyflags import PyFlags, PyFlagsConfig, PyFlagsReach

from jaxphase.config import EnvConfig
from jaxphase.distributions import PYFLAGS_ACTIONS, ActionSpec


def make_env(cfg: EnvConfig) -> tuple[PyFlags, ActionSpec]:
    game = PyFlagsConfig(
        horizon=cfg.horizon, reload_steps=cfg.reload_steps, respawn_min=cfg.respawn_min,
        respawn_max=cfg.respawn_max, opponent_noise=cfg.opponent_noise, map_file=cfg.map_file,
    )
    if cfg.name == "pyflags":
        return PyFlags(game), PYFLAGS_ACTIONS
    if cfg.name == "pyflags-reach":
        return PyFlagsReach(game), PYFLAGS_ACTIONS
    raise ValueError(f"env.name={cfg.name!r}: unknown environment")
