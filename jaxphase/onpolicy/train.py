"""PPO training in the PureJaxRL manner: `make_train(config)` gives pure, jittable init / iteration / chunk.

One iteration = one rollout of num_envs x unroll_length transitions, GAE, then update_epochs passes of
num_minibatches minibatches (all `lax.scan`). `chunk` runs `run.chunk_iterations` iterations; the driver
calls it (vmapped over seeds) between logging and checkpointing.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax

from jaxphase import distributions, method_record
from jaxphase.algorithm import Algorithm
from jaxphase.config import ConfigError, TrainConfig
from jaxphase.envs_registry import make_env, prepare_env
from jaxphase.methods import make_algorithm
from jaxphase.networks import ActorCritic
from jaxphase.normalization import RunningStats
from jaxphase.permutation import permutation as fast_permutation
from jaxphase.ppo.losses import gae
from jaxphase.ppo.rollout import make_rollout
from jaxphase.train_state import EpisodeStats, TrainState

with contextlib.redirect_stdout(io.StringIO()):  # brax imports mjx, which prints "Failed to import warp"
    from brax.envs.wrappers import training as brax_training


@dataclasses.dataclass(frozen=True)
class Trainer:
    """The pure functions of one configuration (all jittable, all vmappable over seeds)."""

    config: TrainConfig
    init: Callable[[jax.Array], TrainState]
    init_seeds: Callable[[jax.Array], TrainState]
    iteration: Callable[[TrainState], tuple[TrainState, dict]]
    chunk: Callable[[TrainState], tuple[TrainState, dict]]
    train: Callable[[jax.Array], tuple[TrainState, dict]]
    apply: Callable
    network: ActorCritic
    env: Any
    action_spec: Any
    algorithm: Algorithm
    demonstrations: Any = None  # reward phasing: the `Demonstrations` its discriminator trains against
    demonstrator: Any = None  # the `envs.contract.Demonstrator` given to make_train (None: the env's own)
    # chunk with the algorithm's shared arrays as an argument: jit(vmap(chunk_shared, in_axes=(0, None)))
    # gives every seed the same single copy (the driver's way; `chunk` closes over them instead)
    chunk_shared: Callable[[TrainState, Any], tuple[TrainState, dict]] | None = None
    optimizer: Any = None
    stochastic_policy: bool = True  # the trained policy is a distribution (sample or its mode); see `act_with`
    # The iteration's two big phases as the iteration itself runs them, for `jaxphase bench ppo --profile`:
    # rollout(model, env_state, episodes, schedule, key) -> (env_state, episodes, schedule, transitions, finished)
    # and sgd(params, opt_state, stats, schedule, data, perms) -> (params, opt_state, losses)
    rollout: Callable | None = None
    sgd: Callable | None = None
    epoch_permutations: Callable | None = None  # k_upd -> (update_epochs, batch) shuffles that sgd takes
    # minibatches(data, perm) -> one epoch's minibatches as the SGD's loss takes them (ppo.minibatch_layout),
    # and minibatch_apply(model, obs) -> the network on such a minibatch's observations
    minibatches: Callable | None = None
    minibatch_apply: Callable | None = None

    def policy_model(self, state: TrainState) -> tuple:
        """What acting reads of a (seed's, or batched) train state: (params, obs_stats)."""
        return state.params, state.obs_stats

    def act_with(self, model: tuple, obs: jax.Array, key: jax.Array, sample: bool = False) -> jax.Array:
        """The trained policy's env action on `obs`: its mode, or (`sample`) a draw as in training. The one way
        to act with a trained policy, on this trainer and the off-policy one (`OffPolicyTrainer.act_with`)."""
        means, log_std, logits, _ = self.apply(model, obs)
        action = (distributions.sample(key, means, log_std, logits) if sample
                  else distributions.mode(means, log_std, logits))
        return distributions.to_env(action, self.action_spec)


def make_optimizer(cfg: TrainConfig) -> optax.GradientTransformation:
    # Injectable hyperparameters: phasing schedules change the learning rate inside jit.
    adam = optax.inject_hyperparams(optax.adam)(learning_rate=cfg.ppo.learning_rate, eps=1e-5)
    return optax.chain(optax.clip_by_global_norm(cfg.ppo.max_grad_norm), adam)


def with_learning_rate(opt_state, learning_rate: jax.Array):
    """`make_optimizer`'s state with its injected learning rate replaced (takes effect at the next update)."""
    clip_state, adam_state = opt_state
    hyper = dict(adam_state.hyperparams)
    hyper["learning_rate"] = jnp.asarray(learning_rate, jnp.asarray(hyper["learning_rate"]).dtype)
    return (clip_state, adam_state._replace(hyperparams=hyper))


def make_train(cfg: TrainConfig, demonstrations: Any = None, env: Any = None, demonstrator: Any = None,
               shuffle_before_rollout: bool = True) -> Trainer:
    """The pure functions of `cfg`. Reward phasing (`method: reward`) trains against `demonstrations`:
    given here, else read from `reward.demo_file`, else collected now from the env's rule demonstrator
    (`reward.demo_episodes` episodes, key from `run.seed`).

    `env`: your own Brax-API env instead of the one `cfg.env` names (docs/extending.md; it needs the
    `envs.contract` attributes), and `demonstrator`: your `envs.contract.Demonstrator` instead of the env's
    `make_demonstrator` (the config's noise settings then do not apply: yours has its own).

    `shuffle_before_rollout=False` draws each epoch's shuffle inside the SGD's epoch loop, after the rollout, as
    the code did before 2026-12-24: the same numbers, slower (`jaxphase bench ppo --profile` times both)."""
    p = cfg.ppo
    raw_env, spec = make_env(cfg.env) if env is None else prepare_env(env, cfg.env)
    if demonstrator is not None:
        check_demonstrator(demonstrator, raw_env, spec)
    env = brax_training.EpisodeWrapper(raw_env, episode_length=raw_env.horizon, action_repeat=1)
    network = ActorCritic(cfg.network, spec.n_continuous, spec.n_binary,
                          intrinsic_value=method_record.get(cfg.method).intrinsic_value)
    optimizer = make_optimizer(cfg)

    def _net(model, obs, method=None):
        """The network on normalised observations; model = (params, obs_stats)."""
        params, stats = model
        return network.apply(params, stats.normalize(obs) if p.normalize_observations else obs, method=method)

    apply = lambda model, obs: _net(model, obs)
    features_major = p.minibatch_layout == "features_major"

    def minibatch_apply(model, obs):
        """The network as the SGD's loss calls it: on a minibatch's observations in `ppo.minibatch_layout`
        (features-major: (obs_size, minibatch), `ActorCritic.features_major`); the outputs batch-major."""
        if not features_major:
            return apply(model, obs)
        params, stats = model
        x = stats.normalize(obs, features_major=True) if p.normalize_observations else obs
        return network.apply(params, x, method=ActorCritic.features_major)
    policy = lambda model, obs: _net(model, obs, ActorCritic.policy)
    value = lambda model, obs: _net(model, obs, ActorCritic.value)
    critic = lambda model, obs: _net(model, obs, ActorCritic.values)  # every value head: (..., heads)
    if method_record.get(cfg.method).saves_demonstrations and demonstrations is None:
        demonstrations = demonstrations_for(cfg, raw_env, spec, demonstrator)
    algo = make_algorithm(cfg, raw_env, policy, spec, demonstrations, demonstrator)
    rollout = make_rollout(env, algo.behaviour, value, p.num_envs, p.unroll_length, p.gamma, algo.needs_next_obs)
    batch = p.batch_size
    minibatch = batch // p.num_minibatches

    def init(key: jax.Array) -> TrainState:
        k_net, k_env, k_run = jax.random.split(key, 3)
        params = network.init(k_net, jnp.zeros((raw_env.observation_size,)))
        env_state = jax.vmap(env.reset)(jax.random.split(k_env, p.num_envs))
        zeros = jnp.zeros((p.num_envs,))
        return TrainState(params=params, opt_state=optimizer.init(params), env_state=env_state,
                          episodes=EpisodeStats(zeros, zeros, zeros), rng=k_run,
                          iteration=jnp.zeros((), jnp.int32), env_steps=jnp.zeros((), jnp.int32),
                          obs_stats=RunningStats.create(raw_env.observation_size),
                          schedule=algo.init_schedule(jax.random.fold_in(key, 7)))

    def update_minibatch(carry, mb):
        params, opt_state, stats, schedule = carry
        grad_fn = jax.value_and_grad(algo.loss, has_aux=True)
        net = lambda prm, obs: minibatch_apply((prm, stats), obs)
        (_, metrics), grads = grad_fn(params, net, mb, schedule)
        updates, opt_state = optimizer.update(grads, opt_state, params)
        params = optax.apply_updates(params, updates)
        return (params, opt_state, stats, schedule), {**metrics, "grad_norm": optax.tree.norm(grads)}

    def epoch_permutations(k_upd: jax.Array) -> jax.Array:
        """(update_epochs, batch): each epoch's shuffle of the batch, `jax.random.permutation`'s exactly, by
        single-array sorts (jaxphase.permutation: several times faster on XLA:CPU). They depend on the key
        alone, so the iteration draws them before its rollout, where XLA:CPU may sort them beside it."""
        return jax.vmap(lambda k: fast_permutation(k, batch))(jax.random.split(k_upd, p.update_epochs))

    def minibatches(data: dict, perm: jax.Array) -> dict:
        """The epoch's minibatches, (num_minibatches, minibatch, ...) in the order of `perm`; features-major
        observations as (num_minibatches, obs_size, minibatch) (`minibatch_apply` takes them so)."""
        out = jax.tree.map(lambda x: x[perm].reshape((p.num_minibatches, minibatch) + x.shape[1:]), data)
        if features_major:
            out["obs"] = jnp.swapaxes(out["obs"], 1, 2)
        return out

    def update_epoch(carry, perm_or_key):
        params, opt_state, stats, schedule, data = carry
        perm = perm_or_key if shuffle_before_rollout else jax.random.permutation(perm_or_key, batch)
        shuffled = minibatches(data, perm)
        (params, opt_state, stats, schedule), metrics = jax.lax.scan(
            update_minibatch, (params, opt_state, stats, schedule), shuffled)
        return (params, opt_state, stats, schedule, data), metrics

    def sgd(params, opt_state, stats, schedule, data, perms):
        """update_epochs passes over the flat batch `data`, num_minibatches minibatches each, in the order of
        `perms` (`epoch_permutations`; with shuffle_before_rollout=False, the epochs' keys)."""
        (params, opt_state, _, _, _), losses = jax.lax.scan(
            update_epoch, (params, opt_state, stats, schedule, data), perms)
        return params, opt_state, losses

    def iteration(state: TrainState, shared: Any = algo.shared) -> tuple[TrainState, dict]:
        rng, k_roll, k_upd = jax.random.split(state.rng, 3)
        # The hooks' keys: apart from the three above and from everything drawn from them.
        k_relabel, k_post = jax.random.split(jax.random.fold_in(state.rng, 3))
        # the shuffles first, so that they are sorted beside the rollout (see epoch_permutations)
        perms = epoch_permutations(k_upd) if shuffle_before_rollout else jax.random.split(k_upd, p.update_epochs)
        model = (state.params, state.obs_stats)
        env_state, episodes, schedule, tr, finished = rollout(model, state.env_state, state.episodes,
                                                              state.schedule, k_roll)
        schedule, schedule_metrics = algo.update_schedule(schedule, finished)
        if algo.pre_relabel is not None:  # e.g. the discriminator trained on this rollout before it labels it
            schedule, pre_metrics = algo.pre_relabel(schedule, tr, model, jax.random.fold_in(k_post, 1), shared)
            schedule_metrics = {**schedule_metrics, **pre_metrics}
        if algo.relabel is not None:  # the discriminator's reward, with the stats it was trained with
            tr, relabel_metrics = algo.relabel(schedule, tr, model, k_relabel)
            schedule_metrics = {**schedule_metrics, **relabel_metrics}
        opt_state = state.opt_state
        if algo.hyperparameters is not None:
            hyper = algo.hyperparameters(schedule)
            opt_state = with_learning_rate(opt_state, hyper["learning_rate"])
            schedule_metrics = {**schedule_metrics, **hyper}
        value_fn = value if algo.advantages is None else critic
        values = value_fn(model, tr["obs"])  # the critic once over the whole rollout: (T, N) (or (T, N, heads))
        last_value = value_fn(model, env_state.obs)
        # As in Brax: statistics updated with this rollout before the SGD passes.
        stats = state.obs_stats.update(tr["obs"]) if p.normalize_observations else state.obs_stats
        if algo.advantages is None:
            adv, target = gae(tr["reward"], values, tr["done"], last_value, p.gamma, p.gae_lambda)
            targets = {"advantage": adv, "target": target}
        else:  # the method's own advantages and value targets (RND: two GAEs over two value heads)
            schedule, targets, adv_metrics = algo.advantages(schedule, tr, values, last_value)
            schedule_metrics = {**schedule_metrics, **adv_metrics}
        data = {"obs": tr["obs"], "action": tr["action"], "log_prob": tr["log_prob"], **targets,
                **{k: tr[k] for k in algo.data_keys}}
        data = jax.tree.map(lambda x: x.reshape((batch,) + x.shape[2:]), data)
        params, opt_state, losses = sgd(state.params, opt_state, stats, schedule, data,
                                        perms)
        if algo.post_update is not None:
            schedule, post_metrics = algo.post_update(schedule, tr, (params, stats), k_post, shared)
            schedule_metrics = {**schedule_metrics, **post_metrics}
        done = finished["done"]
        n = done.sum()
        mean_done = lambda x: jnp.where(n > 0, (x * done).sum() / jnp.maximum(n, 1.0), jnp.nan)
        metrics = {
            "episode_return": mean_done(finished["return"]),
            "episode_score": mean_done(finished["score"]),
            "episode_success": mean_done(finished["success"]),
            "step_success": finished["step_success"].mean(),  # per-step success of this rollout (Fetch's score)
            "target_reward": tr["env_reward"].mean(),  # the env's own reward (no dense term, no bootstrap)
            "episodes": n,
            # a metric may be NaN in minibatches where it is undefined (e.g. demo_log_rho without demonstrator
            # steps); the loss itself must stay plain so that a NaN loss is never averaged away
            **{k: v.mean() if k == "loss" else jnp.nanmean(v) for k, v in losses.items()},
            **schedule_metrics,
        }
        new_state = state.replace(params=params, opt_state=opt_state, env_state=env_state, episodes=episodes,
                                  rng=rng, iteration=state.iteration + 1, env_steps=state.env_steps + batch,
                                  obs_stats=stats, schedule=schedule)
        return new_state, metrics

    def init_seeds(keys: jax.Array) -> TrainState:
        # lax.map, not vmap: jit(vmap(init)) hangs on XLA:CPU with jax 0.10.2 (seen here, 2 cores; the
        # same program runs under lax.map). Initialisation runs once, so the sequential map costs nothing.
        return jax.lax.map(init, keys)

    def chunk_shared(state: TrainState, shared: Any) -> tuple[TrainState, dict]:
        return jax.lax.scan(lambda s, _: iteration(s, shared), state, None, length=cfg.run.chunk_iterations)

    def chunk(state: TrainState) -> tuple[TrainState, dict]:
        # algo.shared closed over: fine for tests and small sizes; the driver passes it as an argument.
        return chunk_shared(state, algo.shared)

    def train(key: jax.Array) -> tuple[TrainState, dict]:
        state = init(key)
        n_chunks = -(-cfg.iterations // cfg.run.chunk_iterations)
        return jax.lax.scan(lambda s, _: iteration(s), state, None, length=n_chunks * cfg.run.chunk_iterations)

    return Trainer(cfg, init, init_seeds, iteration, chunk, train, apply, network, raw_env, spec, algo, demonstrations,
                   demonstrator, chunk_shared, optimizer, rollout=rollout, sgd=sgd,
                   epoch_permutations=epoch_permutations, minibatches=minibatches,
                   minibatch_apply=minibatch_apply)


def check_demonstrator(demonstrator: Any, raw_env: Any, spec: Any) -> None:
    """A one-line error for a demonstrator that is not an `envs.contract.Demonstrator` or whose actions do not
    have the env's shape (traced once with abstract values: nothing runs)."""
    from envs.contract import Demonstrator

    if not isinstance(demonstrator, Demonstrator):
        raise ConfigError(f"demonstrator: expected an envs.contract.Demonstrator, got {type(demonstrator).__name__}")
    state = jax.eval_shape(raw_env.reset, jax.random.PRNGKey(0))
    shapes = {"act": jax.eval_shape(demonstrator.act, state, jax.random.PRNGKey(0))[0].shape}
    if demonstrator.label is not None:
        shapes["label"] = jax.eval_shape(demonstrator.label, state).shape
    for name, shape in shapes.items():
        if tuple(shape) != (spec.size,):
            raise ConfigError(f"demonstrator.{name} gives actions of shape {tuple(shape)}, the env's actions have "
                              f"shape ({spec.size},)")


def demonstrations_for(cfg: TrainConfig, raw_env: Any, spec: Any, demonstrator: Any = None):
    """Reward phasing's demonstrations: `reward.demo_file` (checked against the env) or freshly collected."""
    from jaxphase.reward import demonstrations as demos

    r = cfg.reward
    if r.demo_file:
        return demos.load(r.demo_file, cfg.env.name, raw_env.observation_size, spec.size)
    key = jax.random.fold_in(jax.random.PRNGKey(cfg.run.seed), 0xDE70)
    return demos.collect(raw_env, spec, cfg.env.name, r.demo_episodes, raw_env.horizon, key, r.demo_noise,
                         r.demo_jitter, demonstrator)
