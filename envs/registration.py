"""gymnasium ids for this project's envs (registered by `import envs`).

    gymnasium.make("jaxphase/PyFlags-v0")                          # the JAX simulator, one env
    gymnasium.make_vec("jaxphase/PyFlags-v0", num_envs=64)         # one jitted batch (JaxVectorEnv)
    gymnasium.make("jaxphase/PyFlagsReference-v0")                 # the pymunk reference env
    gymnasium.make("envs:jaxphase/FetchPickAndPlace-v0")           # "envs:" imports the package first; a goal env:
                                                                   # Dict obs + compute_reward (flat=True: Box(31))

Keyword arguments go to the env's config (`PyFlagsConfig` or `FetchConfig`), e.g. `horizon=512`,
`action_space="unit"` (PyFlags) or `backend="mjx"` (Fetch); `make_vec` also takes `autoreset_mode`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

JAX_ENVS = {
    "jaxphase/PyFlags-v0": "pyflags",
    "jaxphase/PyFlagsReach-v0": "pyflags-reach",
    "jaxphase/FetchPickAndPlace-v0": "fetch-pick-and-place",
    "jaxphase/FetchSlide-v0": "fetch-slide",
}
REFERENCE_ENVS = {"jaxphase/PyFlagsReference-v0": "envs.registration:make_reference"}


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


def register_envs() -> None:
    """Registers the ids above with gymnasium (idempotent)."""
    for env_id, name in JAX_ENVS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point="envs.registration:make_single",
                         vector_entry_point="envs.registration:make_vector", kwargs={"name": name})
    for env_id, entry in REFERENCE_ENVS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=entry)
