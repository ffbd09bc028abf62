"""PPO's pieces against direct NumPy computations: GAE, the clipped loss, the action distribution."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxphase import distributions as D
from jaxphase.ppo.losses import gae, ppo_loss


def test_gae_matches_a_numpy_loop():
    rng = np.random.default_rng(0)
    T, N, gamma, lam = 12, 3, 0.97, 0.9
    r, v = rng.normal(size=(T, N)), rng.normal(size=(T, N))
    d = (rng.random((T, N)) < 0.2).astype(np.float64)
    boot = rng.normal(size=N)
    adv, ret = jax.device_get(gae(jnp.asarray(r), jnp.asarray(v), jnp.asarray(d), jnp.asarray(boot), gamma, lam))
    expect = np.zeros((T, N))
    acc = np.zeros(N)
    for t in reversed(range(T)):
        nv = boot if t == T - 1 else v[t + 1]
        delta = r[t] + gamma * (1 - d[t]) * nv - v[t]
        acc = delta + gamma * lam * (1 - d[t]) * acc
        expect[t] = acc
    np.testing.assert_allclose(adv, expect, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(ret, expect + v, rtol=1e-5, atol=1e-6)


def test_log_prob_and_entropy_match_the_formulas():
    rng = np.random.default_rng(1)
    means, log_std, logits = rng.normal(size=(5, 2)), rng.normal(size=(5, 2)) * 0.3, rng.normal(size=(5, 1))
    u = rng.normal(size=(5, 2))
    b = (rng.random((5, 1)) < 0.5).astype(np.float64)
    action = np.concatenate([u, b], -1)
    with jax.enable_x64(True):
        lp = np.asarray(D.log_prob(jnp.asarray(action), jnp.asarray(means), jnp.asarray(log_std), jnp.asarray(logits)))
        ent = np.asarray(D.entropy(jnp.asarray(means), jnp.asarray(log_std), jnp.asarray(logits)))
    std = np.exp(log_std)
    gauss = np.sum(-0.5 * ((u - means) / std) ** 2 - np.log(std) - 0.5 * np.log(2 * np.pi), -1)
    p = 1 / (1 + np.exp(-logits))
    bern = np.sum(np.where(b > 0.5, np.log(p), np.log(1 - p)), -1)
    np.testing.assert_allclose(lp, gauss + bern, rtol=1e-10)
    h = np.sum(np.log(std) + 0.5 * np.log(2 * np.pi * np.e), -1) + np.sum(-p * np.log(p) - (1 - p) * np.log(1 - p), -1)
    np.testing.assert_allclose(ent, h, rtol=1e-10)


def test_sampling_matches_the_distribution_and_env_mapping_round_trips():
    means, log_std, logits = jnp.array([0.3, -0.2]), jnp.array([-1.0, -0.5]), jnp.array([1.2])
    a = jax.vmap(lambda k: D.sample(k, means, log_std, logits))(jax.random.split(jax.random.PRNGKey(0), 20000))
    np.testing.assert_allclose(a[:, :2].mean(0), means, atol=0.02)
    np.testing.assert_allclose(a[:, :2].std(0), jnp.exp(log_std), rtol=0.03)
    np.testing.assert_allclose(a[:, 2].mean(), jax.nn.sigmoid(1.2), atol=0.01)
    env_a = D.to_env(a, D.PYFLAGS_ACTIONS)
    np.testing.assert_allclose(env_a[:, 1], 0.5 + 0.5 * a[:, 1], rtol=1e-6)
    np.testing.assert_allclose(D.from_env(env_a, D.PYFLAGS_ACTIONS), a, atol=1e-5)


def test_ppo_loss_matches_numpy_and_has_finite_gradients():
    rng = np.random.default_rng(2)
    n = 16
    out = (rng.normal(size=(n, 2)), np.full((n, 2), -0.5), rng.normal(size=(n, 1)), rng.normal(size=n))
    apply = lambda params, obs: (out[0] * params["s"], jnp.asarray(out[1]), jnp.asarray(out[2]), out[3] * params["s"])
    action = np.concatenate([rng.normal(size=(n, 2)), (rng.random((n, 1)) < 0.5)], -1)
    batch = {"obs": np.zeros((n, 1)), "action": action, "log_prob": rng.normal(size=n) - 3.0,
             "advantage": rng.normal(size=n), "target": rng.normal(size=n)}
    params = {"s": jnp.asarray(1.0)}
    with jax.enable_x64(True):
        (loss, m), grads = jax.value_and_grad(ppo_loss, has_aux=True)(
            params, apply, jax.tree.map(jnp.asarray, batch), 0.2, 0.5, 0.01, True)
        logp = np.asarray(D.log_prob(jnp.asarray(action), *map(jnp.asarray, out[:3])))
        ent = float(np.mean(D.entropy(*map(jnp.asarray, out[:3]))))
    adv = (batch["advantage"] - batch["advantage"].mean()) / (batch["advantage"].std() + 1e-8)
    ratio = np.exp(logp - batch["log_prob"])
    pg = -np.mean(np.minimum(ratio * adv, np.clip(ratio, 0.8, 1.2) * adv))
    vl = 0.5 * np.mean((out[3] - batch["target"]) ** 2)
    np.testing.assert_allclose(float(loss), pg + 0.5 * vl - 0.01 * ent, rtol=1e-9)
    np.testing.assert_allclose(float(m["pg_loss"]), pg, rtol=1e-9)
    assert np.isfinite(float(grads["s"]))
