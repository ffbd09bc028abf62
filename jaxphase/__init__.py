"""jaxphase: task phasing (curricula from rule-based demonstrators) in JAX."""

import envs as _envs  # noqa: F401  (sets MUJOCO_GL for headless rendering before mujoco is imported)

__version__ = "0.1.0"
