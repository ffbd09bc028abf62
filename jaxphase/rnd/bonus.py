"""RND's parts as pure functions: the intrinsic reward, its normalisation, the predictor's loss and update,
and the two GAEs (extrinsic episodic, intrinsic non-episodic) combined into one advantage."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import optax

from jaxphase.normalization import RunningStats
from jaxphase.ppo.losses import gae
from jaxphase.rnd.networks import FeatureNet


def prediction_error(net: FeatureNet, predictor_params: Any, target_params: Any, obs: jax.Array) -> jax.Array:
    """||f_pred(obs) - f_target(obs)||^2 per observation (..., size) -> (...): the raw intrinsic reward."""
    target = jax.lax.stop_gradient(net.apply(target_params, obs))
    return jnp.sum((net.apply(predictor_params, obs) - target) ** 2, axis=-1)


def predictor_loss(predictor_params: Any, net: FeatureNet, target_params: Any, obs: jax.Array,
                   mask: jax.Array) -> jax.Array:
    """The predictor's MSE (mean over features) averaged over the samples of obs (B, size) where mask (B,) is 1."""
    target = jax.lax.stop_gradient(net.apply(target_params, obs))
    per_sample = jnp.mean((net.apply(predictor_params, obs) - target) ** 2, axis=-1)
    return jnp.sum(per_sample * mask) / jnp.maximum(jnp.sum(mask), 1.0)


def train_predictor(net: FeatureNet, optimizer: optax.GradientTransformation, predictor_params: Any,
                    opt_state: Any, target_params: Any, obs: jax.Array, key: jax.Array, epochs: int,
                    minibatches: int, proportion: float) -> tuple[Any, Any, jax.Array]:
    """`epochs` shuffled passes over obs (B, size) in `minibatches` minibatches, each sample kept with
    probability `proportion` (Burda et al.'s share of experience for the predictor). The target only
    provides the regression targets: its parameters are in no optimiser. Returns (params, opt_state, mean loss)."""
    batch = obs.shape[0]
    per = batch // minibatches
    grad_fn = jax.value_and_grad(predictor_loss)

    def step(carry, x):
        params, state = carry
        mb, mask = x
        loss, grads = grad_fn(params, net, target_params, mb, mask)
        updates, state = optimizer.update(grads, state, params)
        return (optax.apply_updates(params, updates), state), loss

    def epoch(carry, k):
        k_perm, k_mask = jax.random.split(k)
        idx = jax.random.permutation(k_perm, batch)[: minibatches * per].reshape(minibatches, per)
        mask = (jax.random.uniform(k_mask, (minibatches, per)) < proportion).astype(obs.dtype)
        return jax.lax.scan(step, carry, (obs[idx], mask))

    (params, opt_state), losses = jax.lax.scan(epoch, (predictor_params, opt_state), jax.random.split(key, epochs))
    return params, opt_state, losses.mean()


def forward_returns(acc: jax.Array, rewards: jax.Array, gamma: float) -> tuple[jax.Array, jax.Array]:
    """Discounted sums of the intrinsic reward per env, never reset (non-episodic): acc_t = gamma acc_{t-1} + r_t.
    acc (N,) carried over from the last rollout, rewards (T, N) -> (acc after the rollout, (T, N) every acc_t)."""

    def step(a, r):
        a = gamma * a + r
        return a, a

    return jax.lax.scan(step, acc, rewards)


def running_std(stats: RunningStats) -> jax.Array:
    """The std of one-dimensional running statistics (1 before two samples), a scalar."""
    var = jnp.where(stats.count > 1, stats.m2[0] / jnp.maximum(stats.count - 1, 1.0), 1.0)
    return jnp.sqrt(var + 1e-8)


def normalised_reward(raw: jax.Array, acc: jax.Array, return_stats: RunningStats,
                      gamma_int: float) -> tuple[jax.Array, jax.Array, RunningStats]:
    """raw (T, N) intrinsic rewards divided by the running std of their discounted returns (Burda et al.:
    scale only, no mean subtracted). Returns (rewards, acc after the rollout, the updated return statistics)."""
    acc, returns = forward_returns(acc, raw, gamma_int)
    return_stats = return_stats.update(returns.reshape(-1, 1))
    return raw / running_std(return_stats), acc, return_stats


def combined_advantages(ext_reward: jax.Array, int_reward: jax.Array, done: jax.Array, values: jax.Array,
                        last_values: jax.Array, gamma: float, gamma_int: float, lam: float, ext_coef: float,
                        int_coef: float) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """Two GAEs over the two value heads, values (T, N, 2) and last_values (N, 2) = (extrinsic, intrinsic):
    the extrinsic one episodic (`done` ends it), the intrinsic one non-episodic (`done` ignored). Returns
    (ext_coef A_ext + int_coef A_int (T, N), value targets (T, N, 2), A_ext, A_int)."""
    a_ext, ret_ext = gae(ext_reward, values[..., 0], done, last_values[..., 0], gamma, lam)
    a_int, ret_int = gae(int_reward, values[..., 1], jnp.zeros_like(done), last_values[..., 1], gamma_int, lam)
    return ext_coef * a_ext + int_coef * a_int, jnp.stack([ret_ext, ret_int], axis=-1), a_ext, a_int
