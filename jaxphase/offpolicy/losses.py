"""The off-policy objectives: the clipped TD target, the critics' loss and the actor's loss with
Q-filtered behaviour cloning on demonstration samples (Nair et al. 2018)."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def return_bounds(reward_range: tuple[float, float], gamma: float) -> tuple[float, float]:
    """The discounted return's range for per-step rewards in `reward_range` (HER's clip_return)."""
    low, high = reward_range
    return min(low, 0.0) / (1.0 - gamma), max(high, 0.0) / (1.0 - gamma)


def td_target(reward: jax.Array, terminal: jax.Array, next_q: jax.Array, gamma: float,
              bounds: tuple[float, float] | None) -> jax.Array:
    """r + gamma (1 - terminal) Q'(s', a'), clipped to `bounds` (None: not clipped); no gradient."""
    target = reward + gamma * (1.0 - terminal) * next_q
    if bounds is not None:
        target = jnp.clip(target, bounds[0], bounds[1])
    return jax.lax.stop_gradient(target)


def critic_loss(q: jax.Array, target: jax.Array) -> jax.Array:
    """Mean squared TD error, summed over the critics: q (n_critics, B), target (B,)."""
    return jnp.sum(jnp.mean((q - target[None]) ** 2, axis=-1))


def q_filter(q_demo_action: jax.Array, q_policy_action: jax.Array) -> jax.Array:
    """Nair's Q-filter: 1 where the demonstrator's action is valued above the actor's, Q(s, a_d) > Q(s, pi(s))."""
    return (q_demo_action > q_policy_action).astype(q_demo_action.dtype)


def bc_loss(pi_action: jax.Array, demo_action: jax.Array, mask: jax.Array) -> jax.Array:
    """sum over the masked demonstration samples of ||pi(s) - a_demo||^2 (Nair's L_BC, a sum, not a mean)."""
    return jnp.sum(mask * jnp.sum((pi_action - demo_action) ** 2, axis=-1))


def actor_rl_loss(q_pi: jax.Array, pi_action: jax.Array, action_l2: float) -> jax.Array:
    """-E[Q(s, pi(s))] + action_l2 E[pi(s)^2] (HER's actor loss)."""
    return -jnp.mean(q_pi) + action_l2 * jnp.mean(jnp.sum(pi_action**2, axis=-1) / pi_action.shape[-1])


def smoothed_action(action: jax.Array, key: jax.Array, noise: float, noise_clip: float) -> jax.Array:
    """TD3's target policy smoothing: a' + clip(N(0, noise), -noise_clip, noise_clip), kept in [-1, 1]."""
    eps = jnp.clip(noise * jax.random.normal(key, action.shape), -noise_clip, noise_clip)
    return jnp.clip(action + eps, -1.0, 1.0)
