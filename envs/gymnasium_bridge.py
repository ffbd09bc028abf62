"""gymnasium views of the JAX envs: `JaxGymEnv` (one env) and `JaxVectorEnv` (a jitted batch).

Both take any env with Brax's API (`reset(rng)`, `step(state, action)`, `observation_size`, `action_size`):
NumPy in, NumPy out, one compiled program per call kind. An episode ends with `terminated` when the env's
`done` is set (pyflags-reach takes the flag) and with `truncated` when `info["truncation"]` is (the horizon).

`JaxVectorEnv` autoresets as gymnasium 1.x defines it: `autoreset_mode="next_step"` (gymnasium's default:
the step after an episode's last one ignores that env's action and returns its reset observation, reward 0,
neither flag) or `"same_step"` (the last step returns the reset observation; the final one is in
`info["final_obs"]`, masked by `info["_final_obs"]`). The reset happens inside the jitted step.

Per-step info carries the env's scalar metrics and `is_success` where the env has them, with gymnasium's
`_name` masks.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import jax
import jax.numpy as jnp
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

AUTORESET_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}


def action_bounds(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """The env's action bounds: its `action_low`/`action_high` where it has them, else Brax's [-1, 1]."""
    n = env.action_size
    low = np.asarray(getattr(env, "action_low", -np.ones(n)), np.float32).reshape(n)
    high = np.asarray(getattr(env, "action_high", np.ones(n)), np.float32).reshape(n)
    return low, high


def observation_bounds(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """The env's `observation_low`/`observation_high` where it has them, else unbounded."""
    n = env.observation_size
    low = np.asarray(getattr(env, "observation_low", -np.inf), np.float32) * np.ones(n, np.float32)
    high = np.asarray(getattr(env, "observation_high", np.inf), np.float32) * np.ones(n, np.float32)
    return low, high


def _spaces(env: Any) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    obs = gym.spaces.Box(*observation_bounds(env), dtype=np.float32)
    act = gym.spaces.Box(*action_bounds(env), dtype=np.float32)
    return obs, act


def _step_info(state: Any) -> dict[str, jax.Array]:
    """The per-step scalars gymnasium users read: the env's metrics, and `is_success` where it exists."""
    info = {k: v for k, v in state.metrics.items()}
    if "is_success" in state.info:
        info["is_success"] = state.info["is_success"]
    return info


def _flags(state: Any) -> tuple[jax.Array, jax.Array]:
    terminated = state.done > 0
    truncated = jnp.logical_and(state.info["truncation"] > 0, jnp.logical_not(terminated))
    return terminated, truncated


def _numpy(x: jax.Array, dtype=None) -> np.ndarray:
    """A writable NumPy copy (views of device buffers are read-only, and SB3 and torch write into theirs)."""
    return np.array(x, dtype=dtype, copy=True)


def _check_action(action: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(action, np.float32)
    if a.shape != shape:
        raise ValueError(f"action shape {a.shape}: expected {shape}")
    return a


class JaxGymEnv(gym.Env):
    """One JAX env as a `gymnasium.Env` (what `gymnasium.make("jaxphase/...")` returns)."""

    metadata = {"render_modes": []}

    def __init__(self, env: Any, render_mode: str | None = None):
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: allowed values are [None] (use env.render(state))")
        self.env = env
        self.observation_space, self.action_space = _spaces(env)
        self._reset = jax.jit(env.reset)
        self._step = jax.jit(lambda s, a: self._after(env.step(s, a)))
        self.state = None

    @staticmethod
    def _after(state):
        return state, _flags(state), _step_info(state)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        key = jax.random.PRNGKey(int(self.np_random.integers(2**31)))
        self.state = self._reset(key)
        return _numpy(self.state.obs, np.float32), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self.state is None:
            raise RuntimeError("step() before reset(): call reset() first")
        a = _check_action(action, self.action_space.shape)
        self.state, (terminated, truncated), info = self._step(self.state, jnp.asarray(a))
        info = {k: np.asarray(v).item() for k, v in info.items()}
        return (_numpy(self.state.obs, np.float32), float(self.state.reward), bool(terminated), bool(truncated),
                info)


def goal_layout(env: Any) -> dict[str, tuple[int, int]]:
    """Where gymnasium-robotics' three keys sit in a goal env's flat observation (its `goal_slices`, and the
    rest as `observation`)."""
    slices = dict(env.goal_slices)
    taken = sorted(slices.values())
    rest = [(a, b) for a, b in zip([0] + [t[1] for t in taken], [t[0] for t in taken] + [env.observation_size]) if b > a]
    if len(rest) != 1:
        raise ValueError(f"{type(env).__name__}: the observation besides the goals is not one contiguous block")
    return {"observation": rest[0], **slices}


def _goal_space(env: Any, low: np.ndarray | None = None, high: np.ndarray | None = None) -> gym.spaces.Dict:
    layout = goal_layout(env)
    flat_low, flat_high = observation_bounds(env)
    return gym.spaces.Dict({k: gym.spaces.Box(flat_low[a:b], flat_high[a:b], dtype=np.float32)
                            for k, (a, b) in layout.items()})


def _split_goals(layout: dict[str, tuple[int, int]], obs: np.ndarray) -> dict[str, np.ndarray]:
    return {k: np.ascontiguousarray(obs[..., a:b]) for k, (a, b) in layout.items()}


class JaxGoalEnv(JaxGymEnv):
    """A goal-conditioned JAX env (Fetch) with gymnasium-robotics' goal-env interface: a Dict observation
    (observation, achieved_goal, desired_goal), `compute_reward(achieved_goal, desired_goal, info)` on any
    batch of goals (what HER relabels with; SB3's `HerReplayBuffer` calls it) and `info["is_success"]`. What
    `gymnasium.make("jaxphase/fetch-pick-and-place-v0")` returns; `flat=True` gives the flat `Box` view instead."""

    def __init__(self, env: Any, render_mode: str | None = None):
        super().__init__(env, render_mode=render_mode)
        self._layout = goal_layout(env)
        self.observation_space = _goal_space(env)
        self._compute_reward = jax.jit(env.compute_reward)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        obs, info = super().reset(seed=seed, options=options)
        return _split_goals(self._layout, obs), info

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        obs, reward, terminated, truncated, info = super().step(action)
        return _split_goals(self._layout, obs), reward, terminated, truncated, info

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any = None) -> np.ndarray | float:
        """The sparse reward of each (achieved, desired) pair, over any leading batch dims (float32)."""
        out = np.asarray(self._compute_reward(jnp.asarray(achieved_goal, jnp.float32),
                                              jnp.asarray(desired_goal, jnp.float32)), np.float32)
        return float(out) if out.ndim == 0 else out


class JaxVectorEnv(VectorEnv):
    """`num_envs` copies of a JAX env as one `gymnasium.vector.VectorEnv`, stepped by one jitted program."""

    def __init__(self, env: Any, num_envs: int, autoreset_mode: str = "next_step", render_mode: str | None = None,
                 goal_dict: bool = False):
        """`goal_dict`: a goal env's observation as gymnasium-robotics' Dict (see `JaxGoalEnv`)."""
        if int(num_envs) < 1:
            raise ValueError(f"num_envs={num_envs!r}: must be an integer >= 1")
        if autoreset_mode not in AUTORESET_MODES:
            raise ValueError(f"autoreset_mode={autoreset_mode!r}: allowed values are {list(AUTORESET_MODES)}")
        if render_mode is not None:
            raise ValueError(f"render_mode={render_mode!r}: allowed values are [None]")
        self.env = env
        self.num_envs = int(num_envs)
        self.metadata = {"autoreset_mode": AUTORESET_MODES[autoreset_mode]}
        self.render_mode = None
        self.single_observation_space, self.single_action_space = _spaces(env)
        self._layout = goal_layout(env) if goal_dict else None
        if goal_dict:
            self.single_observation_space = _goal_space(env)
            self._compute_reward = jax.jit(env.compute_reward)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._same_step = autoreset_mode == "same_step"
        self._reset_all = jax.jit(lambda key: jax.vmap(env.reset)(jax.random.split(key, self.num_envs)))
        self._step_all = jax.jit(self._batched_step)
        self._state = None
        self._key = None
        self._needs_reset = np.zeros(self.num_envs, bool)

    def _batched_step(self, state, action, key, needs_reset):
        """Step every env, reset the ones whose episode ended (by the autoreset mode); flags and info."""
        env = self.env
        key, sub = jax.random.split(key)
        stepped = jax.vmap(env.step)(state, action)
        fresh = jax.vmap(env.reset)(jax.random.split(sub, self.num_envs))
        terminated, truncated = jax.vmap(_flags)(stepped)
        info = jax.vmap(_step_info)(stepped)
        pick = lambda mask, a, b: jax.tree.map(
            lambda x, y: jnp.where(mask.reshape(mask.shape + (1,) * (x.ndim - 1)), x, y), a, b)
        if self._same_step:
            ended = jnp.logical_or(terminated, truncated)
            nxt = pick(ended, fresh, stepped)
            return nxt, key, nxt.obs, stepped.reward, terminated, truncated, info, stepped.obs, ended
        nxt = pick(needs_reset, fresh, stepped)
        zero = jnp.zeros_like(stepped.reward)
        reward = jnp.where(needs_reset, zero, stepped.reward)
        terminated = jnp.logical_and(terminated, ~needs_reset)
        truncated = jnp.logical_and(truncated, ~needs_reset)
        info = {k: jnp.where(needs_reset, jnp.zeros_like(v), v) for k, v in info.items()}
        ended = jnp.logical_or(terminated, truncated)
        return nxt, key, nxt.obs, reward, terminated, truncated, info, stepped.obs, ended

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        if options:
            raise ValueError(f"options={options!r}: JaxVectorEnv.reset takes no options")
        if seed is not None or self._key is None:
            if isinstance(seed, (list, tuple)):
                seed = seed[0]
            self._key = jax.random.PRNGKey(0 if seed is None else int(seed))
        self._key, sub = jax.random.split(self._key)
        self._state = self._reset_all(sub)
        self._needs_reset = np.zeros(self.num_envs, bool)
        return self._obs(_numpy(self._state.obs, np.float32)), {}

    def _obs(self, flat: np.ndarray) -> np.ndarray | dict[str, np.ndarray]:
        return flat if self._layout is None else _split_goals(self._layout, flat)

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any = None) -> np.ndarray:
        """As `JaxGoalEnv.compute_reward` (goal_dict only)."""
        if self._layout is None:
            raise AttributeError("compute_reward: this vector env was made without goal_dict=True")
        return np.asarray(self._compute_reward(jnp.asarray(achieved_goal, jnp.float32),
                                               jnp.asarray(desired_goal, jnp.float32)), np.float32)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if self._state is None:
            raise RuntimeError("step() before reset(): call reset() first")
        a = _check_action(actions, self.action_space.shape)
        out = self._step_all(self._state, jnp.asarray(a), self._key, jnp.asarray(self._needs_reset))
        self._state, self._key, obs, reward, terminated, truncated, info, final_obs, ended = out
        ended = np.asarray(ended)
        infos: dict[str, Any] = {}
        for k, v in info.items():
            infos[k] = _numpy(v)
            infos[f"_{k}"] = np.ones(self.num_envs, bool)
        if self._same_step:
            if ended.any():
                infos["final_obs"] = self._obs(_numpy(final_obs, np.float32))
                infos["_final_obs"] = ended
        else:
            self._needs_reset = ended
        return (self._obs(_numpy(obs, np.float32)), _numpy(reward, np.float32), _numpy(terminated), _numpy(truncated),
                infos)

    def close_extras(self, **kwargs: Any) -> None:
        self._state = None
