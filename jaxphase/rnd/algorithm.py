"""RND as an `Algorithm` of the PPO loop: a predictor of a fixed random network gives a novelty bonus.

Per iteration: the rollout (the policy acts alone; each transition keeps `next_obs`), then the `advantages`
hook in place of PPO's one GAE: the RND observation statistics take in the rollout's next observations, the
intrinsic reward ||f_pred(s') - f_target(s')||^2 of each step is divided by the running std of its
non-episodic discounted returns, and the advantage is ext_coef x A_ext + int_coef x A_int from an episodic GAE
of the env's reward over the extrinsic value head and a non-episodic one of the intrinsic reward over the
intrinsic head. PPO's update regresses both heads; `post_update` then trains the predictor on the rollout's
next observations. The predictor, its optimiser state, the fixed target's parameters and the running
statistics live in `TrainState.schedule` (an `RNDState`), so a vmap over seeds gives each seed its own and
a checkpoint resumes them exactly.
"""

from __future__ import annotations

from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax
from flax import struct

from jaxphase.algorithm import Algorithm
from jaxphase.config import TrainConfig
from jaxphase.distributions import ActionSpec
from jaxphase.normalization import RunningStats
from jaxphase.ppo.losses import clipped_policy_terms
from jaxphase.ppo.rollout import policy_behaviour
from jaxphase.rnd import bonus
from jaxphase.rnd.networks import FeatureNet


@struct.dataclass
class RNDState:
    predictor_params: Any
    predictor_opt_state: Any
    target_params: Any  # fixed at initialisation: in no optimiser
    obs_stats: RunningStats  # of the next observations, the RND networks' input (apart from PPO's)
    int_acc: jax.Array  # (num_envs,) each env's running discounted intrinsic return, never reset
    return_stats: RunningStats  # (1,) of those returns: the intrinsic reward is divided by their std


def two_head_ppo_loss(params, apply_fn, batch, clip_eps: float, vf_coef: float, ent_coef: float,
                      normalize_advantage: bool):
    """PPO's clipped loss with two value heads: value and target are (B, 2), (extrinsic, intrinsic), and the
    value term is 0.5 (MSE_ext + MSE_int) (Burda et al.'s sum). Returns (loss, metrics)."""
    means, log_std, logits, value = apply_fn(params, batch["obs"])
    pg_loss, ent, approx_kl = clipped_policy_terms(means, log_std, logits, batch, clip_eps, normalize_advantage)
    v_ext, v_int = 0.5 * jnp.mean((value - batch["target"]) ** 2, axis=0)
    v_loss = v_ext + v_int
    loss = pg_loss + vf_coef * v_loss - ent_coef * ent
    return loss, {"loss": loss, "pg_loss": pg_loss, "v_loss": v_loss, "v_loss_ext": v_ext, "v_loss_int": v_int,
                  "entropy": ent, "approx_kl": approx_kl}


def rnd_algorithm(cfg: TrainConfig, raw_env: Any, policy_fn: Callable, spec: ActionSpec) -> Algorithm:
    r, p = cfg.rnd, cfg.ppo
    net = FeatureNet(r.hidden, r.activation, r.features)
    optimizer = optax.adam(r.learning_rate)
    obs_size = raw_env.observation_size

    def init_schedule(key: jax.Array) -> RNDState:
        k_target, k_pred = jax.random.split(key)
        dummy = jnp.zeros((obs_size,))
        target, predictor = net.init(k_target, dummy), net.init(k_pred, dummy)
        return RNDState(predictor, optimizer.init(predictor), target, RunningStats.create(obs_size),
                        jnp.zeros((p.num_envs,)), RunningStats.create(1))

    def advantages(schedule: RNDState, tr: dict, values: jax.Array,
                   last_values: jax.Array) -> tuple[RNDState, dict, dict]:
        stats = schedule.obs_stats.update(tr["next_obs"])
        raw = bonus.prediction_error(net, schedule.predictor_params, schedule.target_params,
                                     stats.normalize(tr["next_obs"], r.obs_clip))
        int_reward, acc, return_stats = bonus.normalised_reward(raw, schedule.int_acc, schedule.return_stats,
                                                                r.gamma_int)
        adv, target, a_ext, a_int = bonus.combined_advantages(
            tr["reward"], int_reward, tr["done"], values, last_values, p.gamma, r.gamma_int, p.gae_lambda,
            r.ext_coef, r.int_coef)
        schedule = schedule.replace(obs_stats=stats, int_acc=acc, return_stats=return_stats)
        metrics = {"int_reward": raw.mean(), "int_reward_normalised": int_reward.mean(),
                   "int_return_std": bonus.running_std(return_stats), "int_value": values[..., 1].mean(),
                   "adv_ext_std": a_ext.std(), "adv_int_std": a_int.std()}
        return schedule, {"advantage": adv, "target": target}, metrics

    def post_update(schedule: RNDState, tr: dict, model, key: jax.Array, shared: Any) -> tuple[RNDState, dict]:
        obs = schedule.obs_stats.normalize(tr["next_obs"].reshape((p.batch_size, obs_size)), r.obs_clip)
        params, opt_state, loss = bonus.train_predictor(net, optimizer, schedule.predictor_params,
                                                        schedule.predictor_opt_state, schedule.target_params, obs,
                                                        key, p.update_epochs, p.num_minibatches,
                                                        r.update_proportion)
        return schedule.replace(predictor_params=params, predictor_opt_state=opt_state), {"predictor_loss": loss}

    def loss(params, net_fn, mb, schedule: RNDState):
        return two_head_ppo_loss(params, net_fn, mb, p.clip_eps, p.vf_coef, p.ent_coef, p.normalize_advantage)

    return Algorithm(init_schedule=init_schedule, behaviour=policy_behaviour(policy_fn, spec), loss=loss,
                     update_schedule=lambda schedule, finished: (schedule, {}), advantages=advantages,
                     post_update=post_update, needs_next_obs=True)
