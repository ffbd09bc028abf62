"""Stable-Baselines3 on the JAX envs: `SB3VecEnv`, a thin `VecEnv` over `JaxVectorEnv` (same-step autoreset).

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from envs.sb3 import SB3VecEnv
    venv = VecMonitor(SB3VecEnv.from_name("pyflags-reach", num_envs=16))
    PPO("MlpPolicy", venv).learn(50_000)

SB3's conventions: `done` is terminated or truncated, the reset observation comes back at once, the last one is
`infos[i]["terminal_observation"]`, and `infos[i]["TimeLimit.truncated"]` marks a time limit (SB3 then
bootstraps from the value of the terminal observation). Needs `stable-baselines3` (the dev extra has it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from envs.gymnasium_bridge import JaxVectorEnv


class SB3VecEnv(VecEnv):
    """A `JaxVectorEnv` as an SB3 `VecEnv` (one jitted batch step per `step_wait`)."""

    def __init__(self, env: Any, num_envs: int, seed: int = 0):
        self.venv = JaxVectorEnv(env, num_envs, autoreset_mode="same_step")
        self._seed = seed
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, self.venv.single_observation_space, self.venv.single_action_space)

    @classmethod
    def from_name(cls, name: str, num_envs: int, seed: int = 0, **config: Any) -> "SB3VecEnv":
        """By env name ("pyflags", "pyflags-reach", "fetch-pick-and-place", "fetch-slide") and config fields."""
        from envs.registration import make_jax_env

        return cls(make_jax_env(name, **config), num_envs, seed)

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if self._seeds[0] is not None else self._seed
        obs, _ = self.venv.reset(seed=seed)
        self._seed = seed + 1
        self._reset_seeds()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, np.float32).reshape(self.venv.action_space.shape)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict]]:
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        scalars = {k: v for k, v in info.items() if not k.startswith("_") and k != "final_obs"}
        infos = []
        for i in range(self.num_envs):
            item = {k: float(v[i]) for k, v in scalars.items()}
            if dones[i]:
                item["terminal_observation"] = info["final_obs"][i]
                item["TimeLimit.truncated"] = bool(truncated[i])
            infos.append(item)
        return obs, reward, dones, infos

    def close(self) -> None:
        self.venv.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        value = None if attr_name == "render_mode" else getattr(self.venv.env, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError(f"set_attr({attr_name!r}): the JAX envs are immutable; build a new SB3VecEnv")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        method = getattr(self.venv.env, method_name)
        return [method(*method_args, **method_kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
