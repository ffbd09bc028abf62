"""FetchPickAndPlace and FetchSlide (gymnasium-robotics v4 semantics) on MJX or MuJoCo C, as Brax envs.

Importing this package adds `--xla_cpu_use_fusion_emitters=false` to XLA_FLAGS when no JAX computation
has run yet (MJX on XLA:CPU needs it; see `envs.fetch.xla_flags`, `JAXPHASE_XLA_FLAGS=keep` opts out).
"""

from envs.fetch import xla_flags

xla_flags.apply()

from envs.fetch.config import BACKENDS, REWARD_FORMS, FetchConfig  # noqa: E402
from envs.fetch.model import TASKS, build_model  # noqa: E402

__all__ = ["BACKENDS", "REWARD_FORMS", "FetchConfig", "TASKS", "build_model", "Fetch", "make_fetch", "rules",
           "observation"]


def __getattr__(name):
    if name in ("Fetch", "make_fetch", "FetchState"):
        from envs.fetch import env

        return getattr(env, name)
    if name in ("rules", "observation"):
        from importlib import import_module

        return import_module(f"envs.fetch.{name}")
    raise AttributeError(f"module 'envs.fetch' has no attribute {name!r}")
