"""jaxphase: task phasing (curricula from rule-based demonstrators) in JAX.

The public API, loaded on first use so that `import jaxphase` stays cheap (no JAX until a name needs it):

    cfg = jaxphase.load_config("pyflags/ppo_cpu.yaml", ["ppo.total_steps=40960"])  # a shipped preset, or a file
    trainer = jaxphase.make_train(cfg)            # the pure functions of PPO's loop (init, iteration, chunk, train)
    result = jaxphase.run_training(cfg, "runs/x")  # or the whole run: logs, checkpoints, plot, summary

Your own env is a Brax-API env with an `episode_metrics` (`EpisodeMetrics`); its rule-based demonstrator is a
`Demonstrator` (docs/extending.md).
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING, Any

import envs as _envs  # noqa: F401  (sets MUJOCO_GL for headless rendering before mujoco is imported)

try:
    __version__ = version("jaxphase")  # the installed package's metadata: pyproject.toml's version
except PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

# public name -> the module it lives in (imported when the name is first read)
_HOMES = {
    "load_config": "jaxphase.config",
    "resolve_config_path": "jaxphase.config",
    "config_from_dict": "jaxphase.config",
    "config_to_dict": "jaxphase.config",
    "ConfigError": "jaxphase.config",
    "TrainConfig": "jaxphase.config",
    "EnvConfig": "jaxphase.config",
    "NetworkConfig": "jaxphase.config",
    "PPOConfig": "jaxphase.config",
    "TemporalConfig": "jaxphase.config",
    "RewardConfig": "jaxphase.config",
    "RNDConfig": "jaxphase.config",
    "PretrainConfig": "jaxphase.config",
    "OffPolicyConfig": "jaxphase.config",
    "HERConfig": "jaxphase.config",
    "SAILConfig": "jaxphase.config",
    "RunConfig": "jaxphase.config",
    "make_train": "jaxphase.onpolicy.train",
    "make_trainer": "jaxphase.runs",
    "run_training": "jaxphase.driver",
    "RunResult": "jaxphase.driver",
    "TrainingDiverged": "jaxphase.driver",
    "EpisodeMetrics": "envs.contract",
    "Demonstrator": "envs.contract",
    "make_jax_env": "envs.registration",
}

__all__ = ["__version__", *_HOMES]

if TYPE_CHECKING:  # the same names for type checkers and editors (tests/test_public_api.py keeps the two equal)
    from envs.contract import Demonstrator, EpisodeMetrics
    from envs.registration import make_jax_env
    from jaxphase.config import (ConfigError, EnvConfig, HERConfig, NetworkConfig, OffPolicyConfig, PPOConfig,
                                 PretrainConfig, RewardConfig, RNDConfig, RunConfig, SAILConfig, TemporalConfig,
                                 TrainConfig, config_from_dict, config_to_dict, load_config, resolve_config_path)
    from jaxphase.driver import RunResult, TrainingDiverged, run_training
    from jaxphase.onpolicy.train import make_train
    from jaxphase.runs import make_trainer


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'jaxphase' has no attribute {name!r}")
    value = getattr(import_module(home), name)
    globals()[name] = value  # later reads skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
