"""Build the environment an `EnvConfig` names, with the action layout the policy samples in.

Our envs by name (`envs.registration.make_jax_env`, shared with the gymnasium ids), or your own
(docs/extending.md): `env.entry_point` ("package.module:function", called with the section's other keys), a
gymnax id (`env.gymnax`) or a Brax env (`env.brax`). Every env comes out with a `horizon` and the
`envs.contract` attributes jaxphase reads; one that lacks the contract is refused in one line.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any

import numpy as np

from envs.contract import episode_metrics_of
from envs.pyflags import PyFlagsConfig
from envs.registration import make_jax_env

from jaxphase.config import ConfigError, EnvConfig
from jaxphase.distributions import FETCH_ACTIONS, PYFLAGS_ACTIONS, UNIT3_ACTIONS, ActionSpec

_API = ("reset", "step", "observation_size", "action_size")


def make_env(cfg: EnvConfig) -> tuple[Any, ActionSpec]:
    if cfg.source:
        return prepare_env(_own_env(cfg), cfg)
    if cfg.name.startswith("fetch-"):
        horizon = 50 if cfg.horizon == PyFlagsConfig().horizon else cfg.horizon
        env = make_jax_env(cfg.name, backend=cfg.backend, reward_form=cfg.reward_form, horizon=horizon)
        return env, FETCH_ACTIONS
    env = make_jax_env(cfg.name, horizon=cfg.horizon, reload_steps=cfg.reload_steps, respawn_min=cfg.respawn_min,
                       respawn_max=cfg.respawn_max, opponent_noise=cfg.opponent_noise, map_file=cfg.map_file,
                       action_space=cfg.action_space)
    return env, UNIT3_ACTIONS if cfg.action_space == "unit" else PYFLAGS_ACTIONS


def prepare_env(env: Any, cfg: EnvConfig | None = None) -> tuple[Any, ActionSpec]:
    """Check that `env` (yours: from an entry point, an adapter or `make_train(cfg, env=...)`) speaks the Brax
    API and the contract, give it a horizon where it has none (the config's `env.horizon`; an env's own
    horizon wins over the config's default), and read its action layout."""
    missing = [a for a in _API if not hasattr(env, a)]
    if missing:
        raise ConfigError(f"env {type(env).__name__} is not a Brax-API env: it has no {', '.join(missing)} "
                          f"(see brax.envs.base.Env)")
    try:
        episode_metrics_of(env)
    except TypeError as err:
        raise ConfigError(str(err)) from None
    from envs.adapters import WithHorizon

    default = EnvConfig().horizon
    own = getattr(env, "horizon", None)
    if own is None:
        env = WithHorizon(env, cfg.horizon if cfg is not None else default)
    elif cfg is not None and cfg.horizon != default and int(own) != cfg.horizon:
        raise ConfigError(f"env.horizon={cfg.horizon}: the env {type(env).__name__} has its own horizon {int(own)}; "
                          f"leave env.horizon out or pass the horizon to the env")
    return env, action_spec_of(env)


def action_spec_of(env: Any) -> ActionSpec:
    """An env's action layout: `action_low` / `action_high` for its continuous dims (default Brax's [-1, 1])
    and `binary_actions` trailing 0/1 dims (default 0)."""
    n_binary = int(getattr(env, "binary_actions", 0))
    n = int(env.action_size) - n_binary
    if n < 0:
        raise ConfigError(f"env {type(env).__name__}: binary_actions={n_binary} exceeds action_size={env.action_size}")
    low = np.broadcast_to(np.asarray(getattr(env, "action_low", -1.0), np.float64).reshape(-1)[:n], (n,))
    high = np.broadcast_to(np.asarray(getattr(env, "action_high", 1.0), np.float64).reshape(-1)[:n], (n,))
    if not np.all(high > low):
        raise ConfigError(f"env {type(env).__name__}: action_high must exceed action_low in every dimension")
    return ActionSpec(low=tuple(float(x) for x in low), high=tuple(float(x) for x in high), n_binary=n_binary)


def _own_env(cfg: EnvConfig) -> Any:
    kwargs = cfg.kwargs_dict
    horizon = None if cfg.horizon == EnvConfig().horizon else cfg.horizon
    try:
        if cfg.source == "gymnax":
            from envs.adapters import GymnaxEnv

            return GymnaxEnv(cfg.gymnax, horizon=horizon, **kwargs)
        if cfg.source == "brax":
            from envs.adapters import BraxTask

            return BraxTask(cfg.brax, horizon=horizon, **kwargs)
        return load_entry_point(cfg.entry_point)(**kwargs)
    except ConfigError:
        raise
    except (ImportError, ValueError, TypeError) as err:
        raise ConfigError(f"env.{cfg.source}={getattr(cfg, cfg.source)!r}: {err}") from None


def load_entry_point(text: str) -> Any:
    """"package.module:function" (found on sys.path, then from the current directory, as `python -m` does) or
    "path/to/file.py:function" (a file, relative to the current directory) -> the function; one-line errors."""
    module_name, sep, attr = text.rpartition(":")
    if not sep or not module_name or not attr:
        raise ConfigError(f"env.entry_point={text!r}: expected 'package.module:function' or 'path/to/file.py:function'")
    try:
        module = _import_file(module_name) if module_name.endswith(".py") else _import_module(module_name)
    except (ImportError, OSError) as err:
        raise ConfigError(f"env.entry_point={text!r}: module {module_name!r} does not import ({err})") from None
    fn = getattr(module, attr, None)
    if fn is None or not callable(fn):
        raise ConfigError(f"env.entry_point={text!r}: {module_name} has no callable {attr!r}")
    return fn


def _import_module(name: str) -> Any:
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError:
        cwd = str(Path.cwd())
        if cwd in sys.path:
            raise
        sys.path.append(cwd)  # a console script's sys.path lacks the current directory that `python -m` has
        return importlib.import_module(name)


def _import_file(path: str) -> Any:
    file = Path(path)
    if not file.is_file():
        raise ImportError(f"no such file: {file}")
    name = f"jaxphase_env_{file.stem}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # before exec: a dataclass in the file looks its module up
    spec.loader.exec_module(module)
    return module
