"""The rule demonstrator's episodes for the off-policy buffers, actions in the learners' [-1, 1] box."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from envs.contract import demonstrator_of


def to_unit(env: Any, action: jax.Array) -> jax.Array:
    """The demonstrator's env action in the actor's [-1, 1] box: PyFlags' game convention is mapped to its
    "unit" action space (`envs.pyflags.dynamics.appendix_to_unit`); Fetch's actions already are."""
    if getattr(getattr(env, "config", None), "action_space", None) == "unit":
        from envs.pyflags.dynamics import appendix_to_unit

        return appendix_to_unit(action)
    return action


def collect_episodes(env: Any, episodes: int, key: jax.Array, noise: float = 0.0) -> dict:
    """`episodes` whole episodes of the env's demonstrator (`make_demonstrator(noise=noise)`, envs.contract)
    as the replay's episode dict: obs (E, T + 1, D), action (E, T, A), reward, terminal (E, T), length (E,).
    One jitted scan x vmap."""
    horizon = env.horizon
    demonstrator = demonstrator_of(env, noise=noise, jitter=0.0)

    def episode(k):
        k_reset, k_run = jax.random.split(k)

        def step(carry, k_step):
            s, alive = carry
            env_action, _ = demonstrator.act(s, k_step)
            a = to_unit(env, env_action)
            nxt = env.step(s, a)
            out = {"obs": s.obs, "action": a, "reward": nxt.reward * alive, "terminal": nxt.done * alive,
                   "alive": alive, "final": nxt.obs}
            return (nxt, alive * (1.0 - nxt.done)), out

        _, out = jax.lax.scan(step, (env.reset(k_reset), jnp.ones(())), jax.random.split(k_run, horizon))
        return {"obs": jnp.concatenate([out["obs"], out["final"][-1:]]), "action": out["action"],
                "reward": out["reward"], "terminal": out["terminal"], "length": out["alive"].sum().astype(jnp.int32)}

    out = jax.jit(jax.vmap(episode))(jax.random.split(key, episodes))
    return jax.tree.map(lambda x: jnp.asarray(np.asarray(x)), out)
