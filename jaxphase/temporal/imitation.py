"""Imitation objectives on demonstrator steps whose gradient does not vanish when the policy drifts.

The appendix's IS term weighs a demonstrator step's policy gradient by rho = pi / q, so once the policy has
moved off the demonstrator's actions (log rho = -18 in the long CPU run, docs/results.md) those steps stop
teaching it anything. Each objective here is a weighted negative log-likelihood of the demonstrator's
actions, whose gradient is the weight times grad log pi, whatever rho is:

- `sil_loss`: advantage-filtered behaviour cloning, weight 1[A > 0] (self-imitation learning, Oh et al. 2018);
- `awr_loss`: advantage-weighted regression, weight min(exp(A / tau), w_max) (Peng et al. 2019);
- `bc_loss`: plain behaviour cloning, weight 1 (`demo_loss: bc`; DAPG's term, Rajeswaran et al. 2018, with
  weight 1 - beta: `demo_loss: dapg`);
- `filtered_bc_loss`: behaviour cloning of the rule label, weight 0 on the RL policy's own steps whose action
  had a positive advantage (`demo_loss: filtered_bc`): the label steps aside where the policy's action did
  better than the critic expected. An on-policy stand-in for Nair et al.'s (2018) Q-filter, which keeps BC
  where Q(s, a_demo) > Q(s, pi(s)): PPO has no critic of the rule's action, so the sign of the taken action's
  advantage A = Q(s, a) - V(s) decides (raw, not normalised: a step beats V, not the batch's mean).

The advantage is the one of the action *taken*. With `bc_target: rule` the imitated action is the rule's,
which the demonstrator took on most of its steps but the RL policy did not take on its own: there the SIL
and AWR weights select steps by the advantage of the policy's action, not of the label.

All take per-step arrays: `logp` the policy's log-probability of the imitated action, `adv` the
(normalised) advantages, `demo` 1 on the steps the term covers (the demonstrator's, or every step with
`temporal.imitation_steps: all`); they average over those steps (0 without any).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def _mean_over_demo(weighted_logp: jax.Array, demo: jax.Array) -> jax.Array:
    return -jnp.sum(demo * weighted_logp) / jnp.maximum(demo.sum(), 1.0)


def sil_loss(logp: jax.Array, adv: jax.Array, demo: jax.Array) -> jax.Array:
    """-mean over demonstrator steps of 1[A > 0] log pi(a|s)."""
    return _mean_over_demo((adv > 0).astype(logp.dtype) * logp, demo)


def awr_loss(logp: jax.Array, adv: jax.Array, demo: jax.Array, temperature: float, max_weight: float) -> jax.Array:
    """-mean over demonstrator steps of min(exp(A / tau), w_max) log pi(a|s); the weights carry no gradient."""
    weight = jax.lax.stop_gradient(jnp.minimum(jnp.exp(adv / temperature), max_weight))
    return _mean_over_demo(weight * logp, demo)


def bc_loss(logp: jax.Array, demo: jax.Array) -> jax.Array:
    """-mean over demonstrator steps of log pi(a|s)."""
    return _mean_over_demo(logp, demo)


def filtered_bc_loss(logp: jax.Array, raw_adv: jax.Array, covered: jax.Array, acted: jax.Array) -> jax.Array:
    """-mean over covered steps of (1 - acted 1[A > 0]) log pi(label|s): no pull toward the label on a step the
    RL policy took (`acted` 1) with a positive advantage. The mean is over all covered steps, so the term
    shrinks as the policy's own actions beat the critic more often."""
    keep = 1.0 - acted * (raw_adv > 0).astype(logp.dtype)
    return _mean_over_demo(keep * logp, covered)


def imitation_loss(kind: str, logp: jax.Array, adv: jax.Array, demo: jax.Array, beta: jax.Array,
                   temperature: float = 1.0, max_weight: float = 20.0, raw_adv: jax.Array | None = None,
                   acted: jax.Array | None = None) -> jax.Array:
    """The `temporal.demo_loss` term before its coefficient (0 for "is", which has none); "dapg" decays
    with the phase: (1 - beta) x BC, so the demonstrator's pull fades as the policy takes over (beta: the
    schedule's value after this rollout's episodes, i.e. the next rollout's)."""
    if kind == "is":
        return jnp.zeros((), logp.dtype)
    if kind == "sil":
        return sil_loss(logp, adv, demo)
    if kind == "awr":
        return awr_loss(logp, adv, demo, temperature, max_weight)
    if kind == "dapg":
        return (1.0 - beta) * bc_loss(logp, demo)
    if kind == "bc":
        return bc_loss(logp, demo)
    if kind == "filtered_bc":
        if raw_adv is None or acted is None:
            raise ValueError("demo_loss='filtered_bc' needs raw_adv and acted (which steps the RL policy took)")
        return filtered_bc_loss(logp, raw_adv, demo, acted)
    raise ValueError(f"temporal.demo_loss={kind!r}: allowed is, sil, awr, dapg, bc, filtered_bc")
