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

Options beyond the appendix (docs/temporal_phasing.md): `z_form="authors"` is the released code's loss, whose
mask sits inside the clip, Z = sum_t max(demo_t rho_t, clip(demo_t rho_t)) (every RL step adds 1 - eps), with
L_RL summed over RL steps and divided by the minibatch size; `demo_loss` adds an imitation term of weight
`imitation_coef` on demonstrator steps (`jaxphase.temporal.imitation`), on the log-likelihood of
batch["bc_action"] (the taken action unless the batch has one); with `imitation_log_std="fixed"` the term
moves only the means and the fire logits and leaves the spread to PPO and the entropy bonus;
`imitation_steps="all"` applies it on every step of the minibatch (the rule action labels the RL steps).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxphase import distributions
from jaxphase.temporal.imitation import imitation_loss


def surrogate_terms(ratio: jax.Array, adv: jax.Array, clip_eps: float) -> tuple[jax.Array, jax.Array]:
    """Per step: the clipped PPO loss term max(-A rho, -A clip(rho)) and the IS weight max(rho, clip(rho))."""
    clipped = jnp.clip(ratio, 1.0 - clip_eps, 1.0 + clip_eps)
    return jnp.maximum(-adv * ratio, -adv * clipped), jnp.maximum(ratio, clipped)


def temporal_loss(params, apply_fn, batch, clip_eps: float, vf_coef: float, ent_coef: float, w_r: jax.Array,
                  importance_sampling: bool, normalize_advantage: bool, log_z_sign: float = -1.0, *,
                  z_form: str = "appendix", demo_loss: str = "is", imitation_coef: float = 0.0,
                  beta: jax.Array | float = 0.0, awr_temperature: float = 1.0, awr_max_weight: float = 20.0,
                  imitation_log_std: str = "learned", imitation_steps: str = "demo",
                  half_width: tuple[float, ...] | None = None, pg_coef: float = 1.0):
    """Loss on one minibatch (obs, action, log_prob = log q, demo, advantage, target); returns (loss, metrics).
    `pg_coef` scales L_RL + L_IS (0: the policy learns from the imitation term alone, DAgger); `imitation_coef`
    may be a traced scalar (the annealed coefficient).

    log_z_sign: -1 (default) adds - w_r log Z to the loss (guided policy search), +1 the spec's literal form.
    With batch["rule"] (the rule player's action, stored space) and `half_width` (the continuous dims' half
    widths), the metric rule_distance is the mean |policy mean - rule action| in env units.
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
    if z_form == "authors":
        rl_loss = jnp.sum(rl * term) / rl.size
        z = jnp.sum(jnp.maximum(demo * ratio, jnp.clip(demo * ratio, 1.0 - clip_eps, 1.0 + clip_eps)))
        has_demo = demo.sum() > 0
    else:
        rl_loss = jnp.where(n_rl > 0, jnp.sum(rl * term) / jnp.maximum(n_rl, 1.0), 0.0)
        z = jnp.sum(demo * weight)
        has_demo = z > 0
    safe_z = jnp.where(has_demo, z, 1.0)
    is_loss = jnp.where(has_demo, jnp.sum(demo * term) / safe_z + log_z_sign * w_r * jnp.log(safe_z), 0.0)
    if not importance_sampling:
        is_loss = jax.lax.stop_gradient(is_loss) * 0.0
    if demo_loss != "is":
        target = batch.get("bc_action", batch["action"])
        spread = jax.lax.stop_gradient(log_std) if imitation_log_std == "fixed" else log_std
        logp_target = distributions.log_prob(target, means, spread, logits)
        covered = demo if imitation_steps == "demo" else jnp.ones_like(demo)
        imitation = imitation_coef * imitation_loss(demo_loss, logp_target, adv, covered, beta, awr_temperature,
                                                    awr_max_weight, raw_adv=batch["advantage"], acted=rl)
    else:
        imitation = jnp.zeros((), logp.dtype)

    v_loss = 0.5 * jnp.mean((value - batch["target"]) ** 2)
    ent = jnp.mean(distributions.entropy(means, log_std, logits))
    loss = pg_coef * (rl_loss + is_loss) + imitation + vf_coef * v_loss - ent_coef * ent
    rl_kl = jnp.sum(rl * ((ratio - 1.0) - log_ratio)) / jnp.maximum(n_rl, 1.0)
    n_demo = demo.sum()  # demo_log_rho: how well pi imitates; NaN (skipped in the mean) without demo steps
    demo_log_rho = jnp.where(n_demo > 0, jnp.sum(demo * log_ratio) / jnp.maximum(n_demo, 1.0), jnp.nan)
    metrics = {"loss": loss, "pg_loss": rl_loss, "is_loss": is_loss, "imitation_loss": imitation,
               "demo_log_rho": demo_log_rho, "v_loss": v_loss, "entropy": ent, "approx_kl": rl_kl}
    if "rule" in batch and half_width is not None:
        n = means.shape[-1]
        gap = jnp.abs(means - batch["rule"][..., :n]) * jnp.asarray(half_width, means.dtype)
        metrics["rule_distance"] = jnp.mean(gap)
        if logits.shape[-1]:  # the binary dims (PyFlags' fire); an env without them has no gap
            metrics["fire_gap"] = jnp.mean(jnp.abs(jax.nn.sigmoid(logits) - batch["rule"][..., n:]))
    return loss, metrics
