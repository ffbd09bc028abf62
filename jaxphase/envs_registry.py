"""Build the environment named in an `EnvConfig` (the only place that maps config names to env classes)."""

from __future__ import annotations

from envs.pyflags import PyFlags, PyFlagsConfig, PyFlagsReach

from jaxphase.config import EnvConfig
from jaxphase.distributions import FETCH_ACTIONS, PYFLAGS_ACTIONS, UNIT3_ACTIONS, ActionSpec


def make_env(cfg: EnvConfig) -> tuple[object, ActionSpec]:
    if cfg.name.startswith("fetch-"):
        from envs.fetch import FetchConfig
        from envs.fetch.env import Fetch

        horizon = 50 if cfg.horizon == PyFlagsConfig().horizon else cfg.horizon
        fetch = FetchConfig(task=cfg.name.removeprefix("fetch-"), backend=cfg.backend, reward_form=cfg.reward_form,
                            horizon=horizon)
        return Fetch(fetch), FETCH_ACTIONS
    game = PyFlagsConfig(
        horizon=cfg.horizon, reload_steps=cfg.reload_steps, respawn_min=cfg.respawn_min,
        respawn_max=cfg.respawn_max, opponent_noise=cfg.opponent_noise, map_file=cfg.map_file,
        action_space=cfg.action_space,
    )
    spec = UNIT3_ACTIONS if cfg.action_space == "unit" else PYFLAGS_ACTIONS
    if cfg.name == "pyflags":
        return PyFlags(game), spec
    if cfg.name == "pyflags-reach":
        return PyFlagsReach(game), spec
    raise ValueError(f"env.name={cfg.name!r}: unknown environment")
