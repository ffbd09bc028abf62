"""gymnasium ids for this project's envs (registered by `import envs`): `jaxphase/<env name>-v0`, the env name
being the one `env.name` takes in a config and the CLI takes.

    gymnasium.make("jaxphase/pyflags-v0")                          # the JAX simulator, one env
    gymnasium.make_vec("jaxphase/pyflags-v0", num_envs=64)         # one jitted batch (JaxVectorEnv)
    gymnasium.make("jaxphase/pyflags-reference-v0")                # the pymunk reference env
    gymnasium.make("envs:jaxphase/fetch-pick-and-place-v0")        # "envs:" imports the package first; a goal env:
                                                                   # Dict obs + compute_reward (flat=True: Box(31))

Keyword arguments go to the env's config (`PyFlagsConfig` or `FetchConfig`), e.g. `horizon=512`,
`action_space="unit"` (PyFlags) or `backend="mjx"` (Fetch); `make_vec` also takes `autoreset_mode`.
The CamelCase ids of earlier releases (`jaxphase/PyFlags-v0`, ...: `DEPRECATED_IDS`) still make the same envs
for one release, with a DeprecationWarning.
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym

ENV_NAMES = ("pyflags", "pyflags-reach", "fetch-pick-and-place", "fetch-slide")


def gym_id(name: str) -> str:
    """The gymnasium id of the env called `name`: "fetch-slide" -> "jaxphase/fetch-slide-v0"."""
    return f"jaxphase/{name}-v0"


JAX_ENVS = {gym_id(name): name for name in ENV_NAMES}
REFERENCE_ENVS = {gym_id("pyflags-reference"): "envs.registration:make_reference"}
# the ids of earlier releases -> today's; registered for one release, each warns when made
DEPRECATED_IDS = {
    "jaxphase/PyFlags-v0": gym_id("pyflags"),  # deprecated
    "jaxphase/PyFlagsReach-v0": gym_id("pyflags-reach"),  # deprecated
    "jaxphase/FetchPickAndPlace-v0": gym_id("fetch-pick-and-place"),  # deprecated
    "jaxphase/FetchSlide-v0": gym_id("fetch-slide"),  # deprecated
    "jaxphase/PyFlagsReference-v0": gym_id("pyflags-reference"),  # deprecated
}


def make_jax_env(name: str, **config: Any) -> Any:
    """The Brax-API env called `name` ("pyflags", "pyflags-reach", "fetch-pick-and-place", "fetch-slide")."""
    if name in ("pyflags", "pyflags-reach"):
        from envs.pyflags import PyFlags, PyFlagsConfig, PyFlagsReach

        return (PyFlags if name == "pyflags" else PyFlagsReach)(PyFlagsConfig(**config))
    if name in ("fetch-pick-and-place", "fetch-slide"):
        from envs.fetch import FetchConfig
        from envs.fetch.env import Fetch

        return Fetch(FetchConfig(task=name.removeprefix("fetch-"), **config))
    raise ValueError(f"env name={name!r}: allowed values are {sorted(JAX_ENVS.values())}")


def make_single(name: str, render_mode: str | None = None, flat: bool = False, **config: Any) -> gym.Env:
    """gymnasium entry point: one JAX env as a `gymnasium.Env`; a goal env (Fetch) with gymnasium-robotics'
    Dict observation and `compute_reward` unless `flat` (the flat Box(31) view)."""
    from envs.gymnasium_bridge import JaxGoalEnv, JaxGymEnv

    env = make_jax_env(name, **config)
    goal = hasattr(env, "goal_slices") and not flat
    return (JaxGoalEnv if goal else JaxGymEnv)(env, render_mode=render_mode)


def make_vector(name: str, num_envs: int = 1, autoreset_mode: str = "next_step", render_mode: str | None = None,
                flat: bool = False, **config: Any) -> gym.vector.VectorEnv:
    """gymnasium vector entry point: `num_envs` JAX envs as one jitted `VectorEnv` (Dict goal observations
    for a goal env unless `flat`)."""
    from envs.gymnasium_bridge import JaxVectorEnv

    env = make_jax_env(name, **config)
    return JaxVectorEnv(env, num_envs, autoreset_mode=autoreset_mode, render_mode=render_mode,
                        goal_dict=hasattr(env, "goal_slices") and not flat)


def make_reference(render_mode: str | None = None, **config: Any) -> gym.Env:
    """gymnasium entry point: the pymunk reference PyFlags env."""
    from envs.pyflags import PyFlagsConfig
    from envs.pyflags.reference import ReferencePyFlags

    return ReferencePyFlags(PyFlagsConfig(**config), render_mode=render_mode)


def _warn_deprecated(old_id: str) -> None:
    warnings.warn(f"gymnasium id {old_id!r} is deprecated and goes in the next release: use "
                  f"{DEPRECATED_IDS[old_id]!r}", DeprecationWarning, stacklevel=4)


def make_single_deprecated(deprecated_id: str, **kwargs: Any) -> gym.Env:
    """gymnasium entry point of an id of earlier releases: a DeprecationWarning, then today's env."""
    _warn_deprecated(deprecated_id)
    if DEPRECATED_IDS[deprecated_id] in REFERENCE_ENVS:
        return make_reference(**kwargs)
    return make_single(**kwargs)


def make_vector_deprecated(deprecated_id: str, **kwargs: Any) -> gym.vector.VectorEnv:
    """gymnasium vector entry point of an id of earlier releases: a DeprecationWarning, then today's batch."""
    _warn_deprecated(deprecated_id)
    return make_vector(**kwargs)


def register_envs() -> None:
    """Registers the ids above with gymnasium (idempotent), and the deprecated ids of earlier releases."""
    for env_id, name in JAX_ENVS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="envs.registration:make_single",
                         vector_entry_point="envs.registration:make_vector", kwargs={"name": name})
    for env_id, entry in REFERENCE_ENVS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=entry)
    for old_id, new_id in DEPRECATED_IDS.items():
        if old_id in gym.registry:
            continue
        if new_id in REFERENCE_ENVS:
            gym.register(old_id, entry_point="envs.registration:make_single_deprecated",
                         kwargs={"deprecated_id": old_id})
        else:
            gym.register(old_id, entry_point="envs.registration:make_single_deprecated",
                         vector_entry_point="envs.registration:make_vector_deprecated",
                         kwargs={"deprecated_id": old_id, "name": JAX_ENVS[new_id]})
