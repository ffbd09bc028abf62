"""The temporal-phasing loss: clipped PPO on RL steps + a self-normalised clipped IS term on demo steps.

With rho_t = pi_theta(a_t|s_t) / q_t (q_t: the behaviour probability stored at collection, the old policy's
on RL steps, the noisy demonstrator's on demonstrator steps):
  L_RL = mean over RL steps of max(-A rho, -A clip(rho, 1 - eps, 1 + eps))
  L_IS = sum_t demo_t max(-A rho, -A clip(rho)) / Z + w_r log Z,   Z = sum_t demo_t max(rho, clip(rho))
  loss = L_RL + L_IS - c_ent H + c_vf L_V     (H and L_V over all steps)
The "no IS" ablation drops L_IS (demonstrator steps then only train the value function).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxphase import distributions


def surrogate_terms(ratio: jax.Array, adv: jax.Array, clip_eps: float) -> tuple[jax.Array, jax.Array]:
    """Per step: the clipped PPO loss term max(-A rho, -A clip(rho)) and the IS weight max(rho, clip(rho))."""
    clipped = jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps)
    return jnp.maximum(-adv * ratio, -adv * clipped), jnp.maximum(ratio, clipped)


def temporal_loss(params, apply_fn, batch, clip_eps: float, vf_coef: float, ent_coef: float, w_r: jax.Array,
                  importance_sampling: bool, normalize_advantage: bool):
    """Loss on one minibatch (obs, action, log_prob = log q, demo, advantage, target); returns (loss, metrics)."""
    means, log_std, logits, value = apply_fn(params, batch["obs"])
    logp = distributions.log_prob(batch["action"], means, log_std, logits)
    adv = batch["advantage"]
    if normalize_advantage:  # over the mixed batch, demonstrator steps included
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    demo = batch["demo"]
    rl = 1.0 - demo
    log_ratio = logp - batch["log_prob"]
    ratio = jnp.exp(log_ratio)
    term, weight = surrogate_terms(ratio, adv, clip_eps)

    n_rl = rl.sum()
    rl_loss = jnp.where(n_rl > 0, jnp.sum(rl * term) / jnp.maximum(n_rl, 1.0), 0.0)
    z = jnp.sum(demo * weight)
    has_demo = z > 0
    safe_z = jnp.where(has_demo, z, 1.0)
    is_loss = jnp.where(has_demo, jnp.sum(demo * term) / safe_z + w_r * jnp.log(safe_z), 0.0)
    if not importance_sampling:
        is_loss = jax.lax.stop_gradient(is_loss) * 0.0

    v_loss = 0.5 * jnp.mean((value - batch["target"]) ** 2)
    ent = jnp.mean(distributions.entropy(means, log_std, logits))
    loss = rl_loss + is_loss + vf_coef * v_loss - ent_coef * ent
    rl_kl = jnp.sum(rl * ((ratio - 1.0) - log_ratio)) / jnp.maximum(n_rl, 1.0)
    return loss, {"loss": loss, "pg_loss": rl_loss, "is_loss": is_loss, "v_loss": v_loss, "entropy": ent,
                  "approx_kl": rl_kl}
