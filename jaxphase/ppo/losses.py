"""GAE and the clipped PPO loss."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxphase import distributions


def gae(rewards, values, dones, bootstrap_value, gamma: float, lam: float):
    """Advantages and value targets over a (T, N) rollout.

    `dones` ends the recursion (terminations and time-outs alike); time-outs are bootstrapped through the
    reward instead (the rollout adds gamma * V(final obs) at truncated steps), as Brax's
    `bootstrap_on_timeout`. Returns (advantages, returns), both (T, N).
    """
    next_values = jnp.concatenate([values[1:], bootstrap_value[None]], axis=0)
    not_done = 1.0 - dones
    deltas = rewards + gamma * not_done * next_values - values

    def back(acc, x):
        delta, nd = x
        acc = delta + gamma * lam * nd * acc
        return acc, acc

    _, adv = jax.lax.scan(back, jnp.zeros_like(bootstrap_value), (deltas, not_done), reverse=True)
    return adv, adv + values


def clipped_policy_terms(means, log_std, logits, batch, clip_eps: float, normalize_advantage: bool):
    """PPO's clipped surrogate, the entropy and the approximate KL on one minibatch: the policy part every
    PPO-family loss shares (this one, RND's two-head loss). Returns (pg_loss, entropy, approx_kl)."""
    logp = distributions.log_prob(batch["action"], means, log_std, logits)
    adv = batch["advantage"]
    if normalize_advantage:
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    log_ratio = logp - batch["log_prob"]
    ratio = jnp.exp(log_ratio)
    pg_loss = -jnp.mean(jnp.minimum(ratio * adv, jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps) * adv))
    ent = jnp.mean(distributions.entropy(means, log_std, logits))
    approx_kl = jnp.mean((ratio - 1.0) - log_ratio)
    return pg_loss, ent, approx_kl


def ppo_loss(params, apply_fn, batch, clip_eps: float, vf_coef: float, ent_coef: float, normalize_advantage: bool):
    """Clipped surrogate + value loss - entropy bonus on one minibatch; returns (loss, metrics)."""
    means, log_std, logits, value = apply_fn(params, batch["obs"])
    pg_loss, ent, approx_kl = clipped_policy_terms(means, log_std, logits, batch, clip_eps, normalize_advantage)
    v_loss = 0.5 * jnp.mean((value - batch["target"]) ** 2)
    loss = pg_loss + vf_coef * v_loss - ent_coef * ent
    return loss, {"loss": loss, "pg_loss": pg_loss, "v_loss": v_loss, "entropy": ent, "approx_kl": approx_kl}
