"""PyFlags: two-tank capture the flag, as a pure-JAX simulator and a pymunk reference env.

The JAX names load lazily, so `envs.pyflags.reference` (NumPy + pymunk) imports without JAX.
"""

from importlib import import_module
from typing import Any

from envs.pyflags.config import PyFlagsConfig, load_map

_LAZY = {
    "PyFlags": "envs.pyflags.env",
    "wrap_for_training": "envs.pyflags.env",
    "GameState": "envs.pyflags.state",
    "Events": "envs.pyflags.state",
    "FRAME_LAYOUT": "envs.pyflags.observation",
    "rule_action": "envs.pyflags.rules",
    "noisy_action": "envs.pyflags.rules",
    "behaviour_log_prob": "envs.pyflags.rules",
    "demonstrator_action": "envs.pyflags.rules",
    "ReferencePyFlags": "envs.pyflags.reference",
}

__all__ = ["PyFlagsConfig", "load_map", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'envs.pyflags' has no attribute {name!r}")

_LAZY["PyFlagsReach"] = "envs.pyflags.reach"
__all__.append("PyFlagsReach")
