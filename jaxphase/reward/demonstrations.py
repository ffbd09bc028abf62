"""Demonstrations for the reward-phasing discriminator: episodes of the jittable rule player, as arrays.

`collect` plays `episodes` full episodes of the env's stochastic rule demonstrator (one `lax.scan` over the
horizon, the episodes as a `vmap`) and keeps, per transition, the observation, the action in the policy's
stored action space, the next observation (the one before any reset), whether the step ended the episode
by termination (time-outs are not terminations: AIRL's shaping term keeps h(s') there), the demonstrator's
behaviour log-probability, and the env's per-step success. `save` / `load` write and read an `.npz` with
the env id and the sizes, and `load` refuses a file recorded on another env or action layout.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from envs.contract import Demonstrator, demonstrator_of, episode_metrics_of
from jaxphase import distributions
from jaxphase.config import ConfigError
from jaxphase.distributions import ActionSpec

FORMAT = "jaxphase-demonstrations-v1"
FIELDS = ("obs", "action", "next_obs", "terminal", "log_prob", "success", "reward")


class DemonstrationsError(ConfigError):
    """A demonstrations file that is missing, unreadable or recorded on another env."""


@dataclasses.dataclass(frozen=True)
class Demonstrations:
    """M transitions of the rule demonstrator (numpy arrays, first axis M) and the env they come from."""

    env_id: str
    obs: np.ndarray  # (M, obs_size)
    action: np.ndarray  # (M, action_size), the policy's stored action space (`distributions.from_env`)
    next_obs: np.ndarray  # (M, obs_size)
    terminal: np.ndarray  # (M,) 1 where the episode terminated (not timed out) at this step
    log_prob: np.ndarray  # (M,) demonstrator's behaviour log-probability of the env action
    success: np.ndarray  # (M,) the env's per-step success metric (0 where the env has none)
    reward: np.ndarray  # (M,) the env's (target) reward
    episodes: int

    @property
    def size(self) -> int:
        return int(self.obs.shape[0])

    def arrays(self) -> dict[str, jax.Array]:
        """The transitions the discriminator reads, as JAX arrays."""
        return {k: jnp.asarray(getattr(self, k)) for k in ("obs", "action", "next_obs", "terminal")}


def collect(env: Any, spec: ActionSpec, env_id: str, episodes: int, horizon: int, key: jax.Array,
            noise: float = 0.0, jitter: float = 0.0, demonstrator: Demonstrator | None = None) -> Demonstrations:
    """Play `episodes` episodes of `horizon` steps with the demonstrator's `act`: `demonstrator`, else the
    env's (`make_demonstrator(noise=noise, jitter=jitter)`, envs.contract).

    `env` is the raw env (Brax API). Steps after an episode terminated early are dropped, so
    M <= episodes x horizon (= for PyFlags and Fetch, which only time out).
    """
    if demonstrator is None:
        try:
            demonstrator = demonstrator_of(env, noise=noise, jitter=jitter)
        except TypeError:
            raise DemonstrationsError(f"env {env_id!r} has no rule demonstrator to collect demonstrations from") from None
    contract = episode_metrics_of(env)

    def episode(k):
        k_reset, k_run = jax.random.split(k)
        state = env.reset(k_reset)

        def step(carry, k_step):
            s, alive = carry
            action, log_q = demonstrator.act(s, k_step)
            nxt = env.step(s, action)
            terminal = nxt.done * alive
            out = {"obs": s.obs, "action": distributions.from_env(action, spec), "next_obs": nxt.obs,
                   "terminal": terminal, "log_prob": log_q,
                   "success": contract.step_success(nxt.reward, nxt.metrics),
                   "reward": nxt.reward, "valid": alive}
            return (nxt, alive * (1.0 - nxt.done)), out

        _, out = jax.lax.scan(step, (state, jnp.ones(())), jax.random.split(k_run, horizon))
        return out

    out = jax.device_get(jax.jit(jax.vmap(episode))(jax.random.split(key, episodes)))  # (E, H, ...)
    valid = np.asarray(out.pop("valid")).reshape(-1) > 0.5
    flat = {k: np.asarray(v).reshape((-1,) + np.shape(v)[2:])[valid].astype(np.float32) for k, v in out.items()}
    return Demonstrations(env_id=env_id, episodes=episodes, **flat)


def save(demos: Demonstrations, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, format=FORMAT, env_id=demos.env_id, episodes=demos.episodes,
                        **{k: getattr(demos, k) for k in FIELDS})
    tmp.replace(path)  # never a half-written file under the final name
    return path


def load(path: str | Path, env_id: str | None = None, obs_size: int | None = None,
         action_size: int | None = None) -> Demonstrations:
    """Read a file written by `save`; with env_id / sizes given, check that it was recorded on that env."""
    path = Path(path)
    if not path.is_file():
        raise DemonstrationsError(f"demonstrations file {str(path)!r} not found")
    try:
        with np.load(path, allow_pickle=False) as data:
            raw = {k: data[k] for k in data.files}
    except (OSError, ValueError) as err:
        raise DemonstrationsError(f"{path}: not a demonstrations file ({err})") from None
    missing = [k for k in ("format", "env_id", "episodes") + FIELDS if k not in raw]
    if missing or str(raw["format"]) != FORMAT:
        raise DemonstrationsError(f"{path}: not a {FORMAT} file (missing {', '.join(missing) or 'format tag'})")
    demos = Demonstrations(env_id=str(raw["env_id"]), episodes=int(raw["episodes"]),
                           **{k: raw[k].astype(np.float32) for k in FIELDS})
    if env_id is not None and demos.env_id != env_id:
        raise DemonstrationsError(f"{path}: recorded on env {demos.env_id!r}, but env.name is {env_id!r}")
    if obs_size is not None and demos.obs.shape[1:] != (obs_size,):
        raise DemonstrationsError(f"{path}: observations of size {demos.obs.shape[1:]}, the env's are ({obs_size},)")
    if action_size is not None and demos.action.shape[1:] != (action_size,):
        raise DemonstrationsError(f"{path}: actions of size {demos.action.shape[1:]}, the env's are ({action_size},)")
    m = demos.size
    bad = [k for k in FIELDS if getattr(demos, k).shape[0] != m]
    if bad:
        raise DemonstrationsError(f"{path}: fields {', '.join(bad)} do not have {m} rows like obs")
    return demos
