"""A warm start on the demonstrations: behaviour cloning of the actor and value pretraining of the critic.

Every method can start from it (`jaxphase pretrain CONFIG --out DIR`, then `jaxphase train ... --init-from
DIR`, or a `pretrain:` block in the train config), so that RP V1, RP V2 and PPO begin from the same
parameters and a comparison isolates what phasing adds. One seed's pretraining is one jitted function of its
fresh `TrainState`: the observation statistics start from the demonstrations' observations, then
`max(bc_steps, value_steps)` Adam steps minimise

    BC:    -mean log pi(a_demo | s) with the log-std held at `pretrain.log_std`
           (the means' squared error over 2 sigma^2, the binary dims' cross-entropy),
    value: vf_coef x mean (V(s) - G)^2, G the discounted return to go of the target reward,

each term while its own step count lasts (both train a shared trunk together). With `dagger_rounds`, DAgger
follows: the clone plays, the rule labels the states it visits, and BC continues on the grown data (the
value term on the demonstrations' rows only); `dagger_keep: best` keeps the parameters whose clone played best
of those measured (after BC and after each round) instead of the last round's. The log-std is then set to
`pretrain.log_std` and the optimiser state is fresh, so RL starts from the cloned policy with no BC momentum.
Episodes are split into a training part and a held-out part (`pretrain.holdout`); the action error of the
policy's mean on the held-out states is measured before and after.
"""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import optax

from envs.contract import demonstrator_of, episode_metrics_of
from jaxphase import distributions
from jaxphase.config import ConfigError, PretrainConfig
from jaxphase.normalization import RunningStats
from jaxphase.train_state import TrainState


def returns_to_go(reward: np.ndarray, episodes: int, gamma: float) -> np.ndarray:
    """(M,) discounted returns to go within each of `episodes` equal-length episodes (truncated at the end)."""
    m = reward.shape[0]
    if episodes < 1 or m % episodes:
        raise ConfigError(f"demonstrations: {m} transitions do not split into {episodes} equal episodes; "
                          f"pretrain needs full-length episodes (the Fetch envs and PyFlags only time out)")
    r = np.asarray(reward, np.float64).reshape(episodes, m // episodes)
    g = np.zeros_like(r)
    acc = np.zeros(episodes)
    for t in range(r.shape[1] - 1, -1, -1):
        acc = r[:, t] + gamma * acc
        g[:, t] = acc
    return g.reshape(-1).astype(np.float32)


def split_episodes(episodes: int, holdout: float, key: jax.Array) -> tuple[np.ndarray, np.ndarray]:
    """Episode indices for training and held out (at least one of each when holdout > 0 and episodes > 1)."""
    order = np.asarray(jax.random.permutation(key, episodes))
    n_out = 0 if holdout <= 0.0 or episodes < 2 else min(episodes - 1, max(1, int(round(holdout * episodes))))
    return np.sort(order[n_out:]), np.sort(order[:n_out])


def demo_dataset(demos: Any, gamma: float, holdout: float, key: jax.Array) -> tuple[dict, dict]:
    """(train, held_out) dicts of obs, action, return as JAX arrays, split by episode."""
    ret = returns_to_go(demos.reward, demos.episodes, gamma)
    per = demos.size // demos.episodes
    train_ep, out_ep = split_episodes(demos.episodes, holdout, key)
    rows = lambda eps: (eps[:, None] * per + np.arange(per)[None, :]).reshape(-1)
    pick = lambda idx: {"obs": jnp.asarray(demos.obs[idx]), "action": jnp.asarray(demos.action[idx]),
                        "return": jnp.asarray(ret[idx])}
    held = pick(rows(out_ep)) if out_ep.size else pick(rows(train_ep[:1]))
    return pick(rows(train_ep)), held


def action_error(policy_fn, model, data: dict) -> jax.Array:
    """Mean squared error of the policy's most likely stored action against the demonstrator's."""
    means, log_std, logits = policy_fn(model, data["obs"])
    return jnp.mean((distributions.mode(means, log_std, logits) - data["action"]) ** 2)


def bc_loss(policy_fn, model, batch: dict, log_std: float) -> jax.Array:
    """-mean log pi(a_demo | s) with the log-std held at `log_std`."""
    means, _, logits = policy_fn(model, batch["obs"])
    fixed = jnp.full_like(means, log_std)
    return -jnp.mean(distributions.log_prob(batch["action"], means, fixed, logits))


def value_loss(value_fn, model, batch: dict) -> jax.Array:
    return jnp.mean((value_fn(model, batch["obs"]) - batch["return"]) ** 2)


def with_log_std(params: Any, log_std: float) -> Any:
    """The network's parameters with its state-independent log-std set to `log_std`."""
    inner = dict(params["params"])
    inner["log_std"] = jnp.full_like(inner["log_std"], log_std)
    return {**params, "params": inner}


def keep_better(best: tuple, candidate: tuple) -> tuple:
    """(success, index, params) of the two with the higher success; the earlier one on a tie."""
    take = candidate[0] > best[0]
    return jax.tree.map(lambda c, b: jnp.where(take, c, b), candidate, best)


def make_pretrain(trainer: Any, demos: Any, cfg: PretrainConfig, key: jax.Array):
    """`pretrain(state, key) -> (state, metrics)` for one seed of `trainer` (jittable, vmappable), and the
    size of the held-out set."""
    from jaxphase.networks import ActorCritic

    tc = trainer.config
    env, spec = trainer.env, trainer.action_spec
    horizon = env.horizon
    contract = episode_metrics_of(env)
    rule_label = None
    if cfg.dagger_rounds:  # DAgger labels the clone's states with the rule: a demonstrator you can query
        demonstrator = getattr(trainer, "demonstrator", None) or demonstrator_of(env, noise=0.0, label="rule")
        if demonstrator.label is None:
            raise ConfigError("pretrain.dagger_rounds > 0 labels the clone's states with the rule's clean action, but "
                             "the demonstrator has no label (act only): set pretrain.dagger_rounds=0")
        rule_label = demonstrator.label
    train, held = demo_dataset(demos, tc.ppo.gamma, cfg.holdout, key)
    n0 = train["obs"].shape[0]
    per_round = cfg.dagger_episodes * horizon
    capacity = n0 + cfg.dagger_rounds * per_round
    # DAgger's states carry no value target (their returns are the clone's, not the demonstrator's)
    pad = lambda x: jnp.concatenate([x, jnp.zeros((capacity - n0,) + x.shape[1:], x.dtype)])
    buffer = {**{k: pad(v) for k, v in train.items()}, "value_w": pad(jnp.ones((n0,)))}
    batch = min(cfg.batch_size, n0)
    first_steps = max(cfg.bc_steps, cfg.value_steps)
    optimizer = optax.chain(optax.clip_by_global_norm(tc.ppo.max_grad_norm), optax.adam(cfg.learning_rate))

    def net(model, obs, method):
        params, stats = model
        return trainer.network.apply(params, stats.normalize(obs) if tc.ppo.normalize_observations else obs,
                                     method=method)

    policy_fn = lambda model, obs: net(model, obs, ActorCritic.policy)
    value_fn = lambda model, obs: net(model, obs, ActorCritic.value)

    def sgd(params, opt_state, stats, data, n, k, steps: int, bc_until, value_until):
        def step(carry, inp):
            params, opt_state = carry
            i, k_step = inp
            mb = jax.tree.map(lambda x: x[jax.random.randint(k_step, (batch,), 0, n)], data)

            def objective(prm):
                model = (prm, stats)
                bc = bc_loss(policy_fn, model, mb, cfg.log_std)
                err = (value_fn(model, mb["obs"]) - mb["return"]) ** 2
                v = jnp.sum(err * mb["value_w"]) / jnp.maximum(jnp.sum(mb["value_w"]), 1.0)
                total = jnp.where(i < bc_until, bc, 0.0) + jnp.where(i < value_until, tc.ppo.vf_coef * v, 0.0)
                return total, (bc, v)

            (_, aux), grads = jax.value_and_grad(objective, has_aux=True)(params)
            updates, opt_state = optimizer.update(grads, opt_state, params)
            return (optax.apply_updates(params, updates), opt_state), aux

        return jax.lax.scan(step, (params, opt_state), (jnp.arange(steps), jax.random.split(k, steps)))

    def play(model, k):
        """The clone's mean action for dagger_episodes episodes: visited states, rule labels, success."""

        def episode(k_ep):
            def body(s, k_step):
                means, log_std, logits = policy_fn(model, s.obs)
                rule = rule_label(s)
                nxt = env.step(s, distributions.to_env(distributions.mode(means, log_std, logits), spec))
                success = contract.step_success(nxt.reward, nxt.metrics)
                return nxt, (s.obs, distributions.from_env(rule, spec), success)

            return jax.lax.scan(body, env.reset(k_ep), jax.random.split(jax.random.fold_in(k_ep, 1), horizon))[1]

        obs, label, success = jax.vmap(episode)(jax.random.split(k, cfg.dagger_episodes))
        flat = lambda x: x.reshape((per_round,) + x.shape[2:])
        return flat(obs), flat(label), success.mean()

    def pretrain(state: TrainState, k: jax.Array) -> tuple[TrainState, dict]:
        k_first, k_rounds = jax.random.split(k)
        stats = RunningStats.create(train["obs"].shape[1]).update(train["obs"]) \
            if tc.ppo.normalize_observations else state.obs_stats
        before = action_error(policy_fn, (state.params, stats), held)
        before_v = value_loss(value_fn, (state.params, stats), held)
        (params, opt_state), (bc_curve, v_curve) = sgd(state.params, optimizer.init(state.params), stats, buffer,
                                                       n0, k_first, first_steps, cfg.bc_steps, cfg.value_steps)
        metrics = {"bc_loss_first": bc_curve[0], "bc_loss_last": bc_curve[-1],
                   "value_loss_first": v_curve[0], "value_loss_last": v_curve[-1]}
        if cfg.dagger_rounds:
            def round_(carry, inp):
                params, opt_state, data, n, best = carry
                index, k_round = inp
                k_play, k_sgd = jax.random.split(k_round)
                obs, label, success = play((params, stats), k_play)
                success = success.astype(jnp.float32)
                best = keep_better(best, (success, index, params))
                data = {**data, "obs": jax.lax.dynamic_update_slice_in_dim(data["obs"], obs, n, 0),
                        "action": jax.lax.dynamic_update_slice_in_dim(data["action"], label, n, 0)}
                n = n + per_round
                value_until = jnp.where(cfg.value_steps > 0, cfg.dagger_steps, 0)
                (params, opt_state), _ = sgd(params, opt_state, stats, data, n, k_sgd, cfg.dagger_steps,
                                             cfg.dagger_steps, value_until)
                return (params, opt_state, data, n, best), success

            # best: (success, index of the measured parameters: 0 after BC, r after round r, params)
            start = (jnp.asarray(-jnp.inf, jnp.float32), jnp.asarray(-1), params)
            (params, opt_state, _, _, best), successes = jax.lax.scan(
                round_, (params, opt_state, buffer, jnp.asarray(n0), start),
                (jnp.arange(cfg.dagger_rounds), jax.random.split(k_rounds, cfg.dagger_rounds)))
            _, _, last = play((params, stats), jax.random.fold_in(k_rounds, 1))
            metrics["dagger_step_success"] = jnp.concatenate([successes, last[None]])  # before each round, and after
            if cfg.dagger_keep == "best":
                _, kept, params = keep_better(best, (last.astype(jnp.float32), jnp.asarray(cfg.dagger_rounds), params))
            else:
                kept = jnp.asarray(cfg.dagger_rounds)
            metrics["dagger_kept"] = kept
        if cfg.bc_steps > 0:
            params = with_log_std(params, cfg.log_std)
        metrics.update({"heldout_action_mse_before": before, "heldout_value_mse_before": before_v,
                        "heldout_action_mse_after": action_error(policy_fn, (params, stats), held),
                        "heldout_value_mse_after": value_loss(value_fn, (params, stats), held)})
        return state.replace(params=params, opt_state=trainer.optimizer.init(params), obs_stats=stats), metrics

    return pretrain, int(held["obs"].shape[0])


def pretrain_seeds(trainer: Any, state: TrainState, demos: Any, cfg: PretrainConfig, seed: int) -> tuple[TrainState, dict]:
    """Pretrain every seed of a batched `state` (one jitted `lax.map`); metrics: mean over seeds and per seed."""
    if not cfg.enabled:
        return state, {}
    key = jax.random.fold_in(jax.random.PRNGKey(seed), 0xB0C)
    fn, held = make_pretrain(trainer, demos, cfg, key)
    seeds = jax.tree.leaves(state.iteration)[0].shape[0]
    keys = jax.random.split(jax.random.fold_in(key, 1), seeds)
    state, metrics = jax.jit(lambda s, k: jax.lax.map(lambda a: fn(*a), (s, k)))(state, keys)
    metrics = jax.device_get(metrics)
    curve = metrics.pop("dagger_step_success", None)
    kept = metrics.pop("dagger_kept", None)
    summary = {k: float(np.mean(v)) for k, v in metrics.items()}
    if curve is not None:  # (seeds, rounds + 1): the clone's per-step success before each round and at the end
        summary["dagger_step_success"] = [float(x) for x in np.mean(curve, 0)]
        summary["dagger_step_success_per_seed"] = np.asarray(curve).round(4).tolist()
        summary["dagger_kept_per_seed"] = [int(x) for x in np.asarray(kept)]  # 0: after BC, r: after round r
    summary.update({f"{k}_per_seed": [float(x) for x in v] for k, v in metrics.items() if k.startswith("heldout")})
    summary.update({"heldout_transitions": held, "demo_transitions": demos.size, "demo_episodes": demos.episodes,
                    "bc_steps": cfg.bc_steps, "value_steps": cfg.value_steps, "log_std": cfg.log_std,
                    "dagger_rounds": cfg.dagger_rounds, "dagger_episodes": cfg.dagger_episodes,
                    "dagger_steps": cfg.dagger_steps, "dagger_keep": cfg.dagger_keep})
    if not math.isfinite(summary["bc_loss_last"]):
        raise ConfigError("pretrain diverged (non-finite behaviour-cloning loss); lower pretrain.learning_rate")
    return state, summary
