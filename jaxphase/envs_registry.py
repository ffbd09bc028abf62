"""Build the environment named in an `EnvConfig`, with the action layout the policy samples in.

The name -> env class map is `envs.registration.make_jax_env` (shared with the gymnasium ids); this module
turns the preset's `env:` block into that call's config fields and picks the `ActionSpec`.
"""

from __future__ import annotations

from envs.pyflags import PyFlagsConfig
from envs.registration import make_jax_env

from jaxphase.config import EnvConfig
from jaxphase.distributions import FETCH_ACTIONS, PYFLAGS_ACTIONS, UNIT3_ACTIONS, ActionSpec


def make_env(cfg: EnvConfig) -> tuple[object, ActionSpec]:
    if cfg.name.startswith("fetch-"):
        horizon = 50 if cfg.horizon == PyFlagsConfig().horizon else cfg.horizon
        env = make_jax_env(cfg.name, backend=cfg.backend, reward_form=cfg.reward_form, horizon=horizon)
        return env, FETCH_ACTIONS
    env = make_jax_env(cfg.name, horizon=cfg.horizon, reload_steps=cfg.reload_steps, respawn_min=cfg.respawn_min,
                       respawn_max=cfg.respawn_max, opponent_noise=cfg.opponent_noise, map_file=cfg.map_file,
                       action_space=cfg.action_space)
    return env, UNIT3_ACTIONS if cfg.action_space == "unit" else PYFLAGS_ACTIONS
