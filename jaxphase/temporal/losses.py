"""The temporal-phasing loss: clipped PPO on RL steps + a self-normalised clipped IS term on demo steps.

With rho_t = pi_theta(a_t|s_t) / q_t (q_t: the behaviour probability stored at collection, the old policy's
on RL steps, the noisy demonstrator's on demonstrator steps):
  L_RL = mean over RL steps of max(-A rho, -A clip(rho, 1 - eps, 1 + eps))
  L_IS = sum_t demo_t max(-A rho, -A clip(rho)) / Z - w_r log Z,   Z = sum_t demo_t max(rho, clip(rho))
  loss = L_RL + L_IS - c_ent H + c_vf L_V     (H and L_V over all steps)
The regulariser is guided policy search's (Levine and Koltun 2013), whose IS objective
sum rho r / Z + w_r log Z is *maximised*: in a loss it is - w_r log Z, which raises the policy's probability
of the demonstrator's actions (grad log Z = sum rho grad log pi / Z over the steps whose weight is not
clipped from below). The spec writes + w_r log Z next to the
negated surrogate; `temporal.log_z: minimise` gives that literal form (an ablation: it pushes the policy off the
demonstrator's actions, more so the larger w_r, which the adaptation raises when returns do not improve).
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
                  importance_sampling: bool, normalize_advantage: bool, log_z_sign: float = -1.0):
    """Loss on one minibatch (obs, action, log_prob = log q, demo, advantage, target); returns (loss, metrics).

    log_z_sign: -1 (default) adds - w_r log Z to the loss (guided policy search), +1 the spec's literal form.
    """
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
    is_loss = jnp.where(has_demo, jnp.sum(demo * term) / safe_z + log_z_sign * w_r * jnp.log(safe_z), 0.0)
    if not importance_sampling:
        is_loss = jax.lax.stop_gradient(is_loss) * 0.0

    v_loss = 0.5 * jnp.mean((value - batch["target"]) ** 2)
    ent = jnp.mean(distributions.entropy(means, log_std, logits))
    loss = rl_loss + is_loss + vf_coef * v_loss - ent_coef * ent
    rl_kl = jnp.sum(rl * ((ratio - 1.0) - log_ratio)) / jnp.maximum(n_rl, 1.0)
    n_demo = demo.sum()  # demo_log_rho: how well pi imitates; NaN (skipped in the mean) without demo steps
    demo_log_rho = jnp.where(n_demo > 0, jnp.sum(demo * log_ratio) / jnp.maximum(n_demo, 1.0), jnp.nan)
    return loss, {"loss": loss, "pg_loss": rl_loss, "is_loss": is_loss, "demo_log_rho": demo_log_rho,
                  "v_loss": v_loss, "entropy": ent, "approx_kl": rl_kl}
