"""The inverse-RL discriminator of reward phasing: AIRL (state-only, the default) or GAIL.

AIRL: f(s, s') = g(s) + gamma (1 - terminal) h(s') - h(s) with g, h ReLU MLPs, and the discriminator's
logit is f - log pi(a|s), so D = sigmoid(f - log pi). GAIL: the logit is an MLP of (s, a). Both give the
dense reward r_IRL = -log(1 - D) = softplus(logit) by default (`dense_reward` has the other forms), and are
trained with the logistic loss
-E_policy[log(1 - D)] - E_demo[log D] = E_policy[softplus(l)] + E_demo[softplus(-l)].
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax

from jaxphase.config import IRL_REWARDS


class _MLP(nn.Module):
    hidden: tuple[int, ...]

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        for width in self.hidden:
            x = nn.relu(nn.Dense(width)(x))
        return nn.Dense(1)(x)[..., 0]


class Discriminator(nn.Module):
    """`__call__(batch, log_pi) -> logit`; batch has obs, action, next_obs, terminal (leading axes any)."""

    kind: str = "airl"
    hidden: tuple[int, ...] = (128, 128)
    gamma: float = 0.99

    def setup(self) -> None:
        if self.kind == "airl":
            self.g = _MLP(self.hidden)
            self.h = _MLP(self.hidden)
        elif self.kind == "gail":
            self.d = _MLP(self.hidden)
        else:
            raise ValueError(f"reward.discriminator={self.kind!r}: allowed airl, gail")

    def shaping(self, obs: jax.Array, next_obs: jax.Array, terminal: jax.Array) -> jax.Array:
        """AIRL's f(s, s')."""
        return self.g(obs) + self.gamma * (1.0 - terminal) * self.h(next_obs) - self.h(obs)

    def __call__(self, batch: dict, log_pi: jax.Array) -> jax.Array:
        if self.kind == "airl":
            return self.shaping(batch["obs"], batch["next_obs"], batch["terminal"]) - log_pi
        return self.d(jnp.concatenate([batch["obs"], batch["action"]], axis=-1))


def dense_reward(logit: jax.Array, log_pi: jax.Array | None = None, form: str = "softplus") -> jax.Array:
    """The dense reward the policy is trained on, from the discriminator's logit.

    "softplus": r_IRL = -log(1 - D) = softplus(logit), the spec's form. "logit": log D - log(1 - D) = the logit
    itself (AIRL paper's generator reward). "shaping": AIRL's f(s, s') = logit + log pi, with no log pi term, so
    the reward pays nothing for the policy's entropy (how imitation's AIRL trains its generator).
    """
    if form == "softplus":
        return jax.nn.softplus(logit)
    if form == "logit":
        return logit
    if form == "shaping":
        return logit + log_pi
    raise ValueError(f"reward.irl_reward={form!r}: allowed {', '.join(IRL_REWARDS)}")


def loss(logit_policy: jax.Array, logit_demo: jax.Array, label_smoothing: float = 0.0) -> jax.Array:
    """-E_policy[log(1 - D)] - E_demo[log D], D = sigmoid(logit); with label smoothing eps the targets are
    1 - eps for demonstrations and eps for the policy (each side also pays eps x the other label's loss)."""
    e = label_smoothing
    policy_side = (1.0 - e) * jax.nn.softplus(logit_policy) + e * jax.nn.softplus(-logit_policy)
    demo_side = (1.0 - e) * jax.nn.softplus(-logit_demo) + e * jax.nn.softplus(logit_demo)
    return jnp.mean(policy_side) + jnp.mean(demo_side)


def gradient_penalty(logit_fn, batch: dict) -> jax.Array:
    """E ||d logit / d (obs, next_obs)||^2 over `batch` (R1 of Mescheder et al. 2018 when it holds the
    demonstrations); `logit_fn(transition)` is the logit of one transition (no batch axis). The penalty keeps
    the logit smooth, so the discriminator cannot separate the two sides by a sharp edge in state space."""

    def one(tr: dict) -> jax.Array:
        g_obs, g_next = jax.grad(lambda o, n: logit_fn({**tr, "obs": o, "next_obs": n}), argnums=(0, 1))(
            tr["obs"], tr["next_obs"])
        return jnp.sum(g_obs**2) + jnp.sum(g_next**2)

    return jnp.mean(jax.vmap(one)(batch))


def accuracy(logit_policy: jax.Array, logit_demo: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Shares classified right: policy transitions with D < 1/2, demo transitions with D > 1/2."""
    return jnp.mean(logit_policy < 0.0), jnp.mean(logit_demo > 0.0)


def update(disc: Discriminator, optimizer: optax.GradientTransformation, params, opt_state,
           policy: dict, demo: dict, label_smoothing: float = 0.0,
           grad_penalty: float = 0.0) -> tuple[object, object, dict]:
    """One gradient step on a policy minibatch and a demo minibatch (each: the batch fields + `log_pi`)."""

    def objective(prm):
        lp = disc.apply(prm, policy, policy["log_pi"])
        ld = disc.apply(prm, demo, demo["log_pi"])
        acc_p, acc_d = accuracy(lp, ld)
        value = loss(lp, ld, label_smoothing)
        metrics = {"disc_acc_policy": acc_p, "disc_acc_demo": acc_d}
        if grad_penalty > 0.0:
            gp = gradient_penalty(lambda tr: disc.apply(prm, tr, tr["log_pi"]), demo)
            value = value + grad_penalty * gp
            metrics["disc_grad_penalty"] = gp
        return value, metrics

    (value, metrics), grads = jax.value_and_grad(objective, has_aux=True)(params)
    updates, opt_state = optimizer.update(grads, opt_state, params)
    return optax.apply_updates(params, updates), opt_state, {"disc_loss": value, **metrics}
