"""The off-policy trainer, in the shape of PPO's `make_train`: pure init / iteration / chunk over a pytree.

One iteration (HER's "cycle"): play `offpolicy.num_envs` whole episodes with the exploring actor, store them,
then `offpolicy.updates` gradient steps. `method: her_demos` is DDPG with HER relabelling and a separate
demonstration buffer whose samples get Q-filtered behaviour cloning (Nair et al. 2018); the targets follow
the online nets once per iteration, as in HER's code. `method: sail` is TD3 (twin critics, target
smoothing, delayed actor and target updates) on the env's reward plus a GAIL discriminator's logit, with
SAIL's self-adaptive teacher buffer (Zhu et al. 2022). docs/baselines.md lists what differs from the papers.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import jax
import jax.numpy as jnp
import optax
from flax import struct

from envs.contract import episode_metrics_of
from jaxphase import method_record
from jaxphase.config import TrainConfig
from jaxphase.envs_registry import make_env
from jaxphase.normalization import RunningStats
from jaxphase.offpolicy import her, losses, replay
from jaxphase.offpolicy.hooks import OffPolicyHooks
from jaxphase.offpolicy.demonstrations import collect_episodes
from jaxphase.offpolicy.networks import Actor, Critics


@struct.dataclass
class OffPolicyState:
    actor: Any
    critic: Any
    actor_target: Any
    critic_target: Any
    actor_opt: Any
    critic_opt: Any
    replay: replay.EpisodeBuffer
    obs_stats: RunningStats
    rng: jax.Array
    iteration: jax.Array  # () int32
    env_steps: jax.Array  # () int32
    updates: jax.Array  # () int32, gradient steps so far (TD3's delay counts them)
    teacher: Any = None  # SAIL: the teacher EpisodeBuffer
    disc: Any = None  # SAIL: (discriminator params, optimiser state)


@dataclasses.dataclass(frozen=True)
class Shared:
    """What every seed reads and none changes, passed to the chunk as one unbatched argument."""

    shared: Any = None  # her_demos: the demonstration EpisodeBuffer; sail: None


@dataclasses.dataclass(frozen=True)
class OffPolicyTrainer:
    config: TrainConfig
    init: Callable[[jax.Array], OffPolicyState]
    init_seeds: Callable[[jax.Array], OffPolicyState]
    iteration: Callable
    chunk: Callable
    chunk_shared: Callable
    train: Callable
    act: Callable  # (state, obs) -> the deterministic action in [-1, 1] (evaluation)
    rollout: Callable  # (state, key) -> (episodes, figures): one cycle's play, nothing stored
    gradient_steps: Callable  # (state, shared, key) -> (state, metrics): one cycle's `offpolicy.updates` steps
    env: Any
    action_spec: Any
    algorithm: Shared
    demonstrations: Any = None  # the driver's reward-phasing demonstrations slot: unused here
    stochastic_policy: bool = False  # a deterministic actor: `act_with` ignores `sample`

    def policy_model(self, state: OffPolicyState) -> OffPolicyState:
        """What acting reads of a train state: the state itself (the actor's parameters and obs statistics)."""
        return state

    def act_with(self, model: OffPolicyState, obs: jax.Array, key: jax.Array, sample: bool = False) -> jax.Array:
        """The deterministic actor's env action on `obs` (`key` and `sample` are unused: no exploration noise in
        evaluation). As `Trainer.act_with`, the one way to act with a trained policy."""
        del key, sample
        return self.act(model, obs)


def make_train(cfg: TrainConfig, demo_episodes: dict | None = None) -> OffPolicyTrainer:
    """The pure functions of `cfg` (`method: her_demos` or `sail`). The demonstration episodes are played by
    the env's rule demonstrator (key from `run.seed`) unless given."""
    o = cfg.offpolicy
    raw_env, spec = make_env(cfg.env)
    hooks: OffPolicyHooks = method_record.get(cfg.method).options["hooks"](cfg, raw_env)
    horizon = raw_env.horizon
    contract = episode_metrics_of(raw_env)
    obs_size, action_size = raw_env.observation_size, spec.size
    n = o.num_envs
    actor = Actor(o.hidden, o.activation, action_size)
    critics = Critics(o.hidden, o.activation, hooks.n_critics)
    actor_optimizer = optax.adam(o.actor_learning_rate)
    critic_optimizer = optax.adam(o.critic_learning_rate)
    bounds = losses.return_bounds(raw_env.reward_range, o.gamma) if o.clip_return else None
    capacity = max(1, o.buffer_size // horizon)
    slices = raw_env.goal_slices if hooks.relabel_goals else None
    if demo_episodes is None:
        key = jax.random.fold_in(jax.random.PRNGKey(cfg.run.seed), 0xDE70)
        demo_episodes = collect_episodes(raw_env, hooks.demo_episodes, key, hooks.demo_noise)
    demo_buffer = replay.from_episodes(demo_episodes)
    demo_batch, teacher_batch = hooks.demo_batch, hooks.teacher_batch

    def norm(stats: RunningStats, obs: jax.Array) -> jax.Array:
        return stats.normalize(obs) if o.normalize_observations else obs

    def init(key: jax.Array) -> OffPolicyState:
        k_actor, k_critic, k_disc, k_run = jax.random.split(key, 4)
        obs0, act0 = jnp.zeros((obs_size,)), jnp.zeros((action_size,))
        a_params, c_params = actor.init(k_actor, obs0), critics.init(k_critic, obs0, act0)
        # Observation statistics start from the demonstrations, as the agent's first batches mix them in.
        stats = RunningStats.create(obs_size).update(demo_episodes["obs"])
        teacher = d_state = None
        if hooks.init_extra is not None:
            teacher, d_state = hooks.init_extra(k_disc, obs0, act0, demo_episodes, horizon)
        return OffPolicyState(actor=a_params, critic=c_params, actor_target=a_params, critic_target=c_params,
                              actor_opt=actor_optimizer.init(a_params), critic_opt=critic_optimizer.init(c_params),
                              replay=replay.create(capacity, horizon, obs_size, action_size), obs_stats=stats,
                              rng=k_run, iteration=jnp.zeros((), jnp.int32), env_steps=jnp.zeros((), jnp.int32),
                              updates=jnp.zeros((), jnp.int32), teacher=teacher, disc=d_state)

    def explore(state: OffPolicyState, obs: jax.Array, key: jax.Array) -> jax.Array:
        """HER's exploration: actor + N(0, noise_eps), clipped; a uniform action with prob random_eps."""
        k_noise, k_rand, k_use = jax.random.split(key, 3)
        a = actor.apply(state.actor, norm(state.obs_stats, obs))
        a = jnp.clip(a + o.noise_eps * jax.random.normal(k_noise, a.shape), -1.0, 1.0)
        uniform = jax.random.uniform(k_rand, a.shape, minval=-1.0, maxval=1.0)
        return jnp.where(jax.random.uniform(k_use, a.shape[:-1] + (1,)) < o.random_eps, uniform, a)

    def rollout(state: OffPolicyState, key: jax.Array) -> tuple[dict, dict]:
        """n whole episodes from fresh resets: (episodes for the buffer, per-episode figures)."""
        k_reset, k_run = jax.random.split(key)
        env_state = jax.vmap(raw_env.reset)(jax.random.split(k_reset, n))

        def step(carry, k):
            s, alive = carry
            a = explore(state, s.obs, k)
            nxt = jax.vmap(raw_env.step)(s, a)
            m = nxt.metrics
            out = {"obs": s.obs, "action": a, "reward": nxt.reward * alive, "terminal": nxt.done * alive,
                   "alive": alive, "score": contract.step_score(nxt.reward, m) * alive,
                   "step_success": contract.step_success(nxt.reward, m), "final_obs": nxt.obs}
            return (nxt, alive * (1.0 - nxt.done)), out

        _, out = jax.lax.scan(step, (env_state, jnp.ones((n,))), jax.random.split(k_run, horizon))
        swap = lambda x: jnp.swapaxes(x, 0, 1)  # (T, n, ...) -> (n, T, ...)
        obs = jnp.concatenate([swap(out["obs"]), out["final_obs"][-1][:, None]], axis=1)
        length = out["alive"].sum(0).astype(jnp.int32)
        episodes = {"obs": obs, "action": swap(out["action"]), "reward": swap(out["reward"]),
                    "terminal": swap(out["terminal"]), "length": length}
        figures = {"episode_return": out["reward"].sum(0), "episode_score": out["score"].sum(0),
                   "episode_success": out["step_success"][-1], "step_success": out["step_success"].mean(0)}
        return episodes, figures

    def draw(state: OffPolicyState, shared: Any, key: jax.Array) -> tuple[dict, int]:
        """A minibatch: agent samples, then demonstration (her_demos) or teacher (sail) samples last."""
        k_agent, k_demo = jax.random.split(key)
        n_agent = o.batch_size - demo_batch - teacher_batch  # Nair's 1024 holds its 128 demonstration samples
        parts = [(state.replay, n_agent, k_agent)]
        if demo_batch:
            parts.append((shared, demo_batch, k_demo))
        if teacher_batch:
            parts.append((state.teacher, teacher_batch, k_demo))
        samples = [her.sample_her(buf, k, m, cfg.her.k, slices, raw_env.compute_reward) if hooks.relabel_goals
                   else replay.sample(buf, k, m) for buf, m, k in parts]
        return jax.tree.map(lambda *x: jnp.concatenate(x), *samples), n_agent

    def update(carry: tuple[OffPolicyState, Any], key: jax.Array):
        state, shared = carry
        k_batch, k_smooth = jax.random.split(key)
        batch, n_agent = draw(state, shared, k_batch)
        stats = state.obs_stats
        obs_n, next_n = norm(stats, batch["obs"]), norm(stats, batch["next_obs"])
        reward = batch["reward"] if hooks.shaped_reward is None else hooks.shaped_reward(state, batch, obs_n)
        next_a = actor.apply(state.actor_target, next_n)
        if hooks.target_action is not None:
            next_a = hooks.target_action(next_a, k_smooth)
        next_q = jnp.min(critics.apply(state.critic_target, next_n, next_a), axis=0)
        target = losses.td_target(reward, batch["terminal"], next_q, o.gamma, bounds)

        def critic_objective(c_params):
            q = critics.apply(c_params, obs_n, batch["action"])
            return losses.critic_loss(q, target), q

        (c_loss, q), c_grads = jax.value_and_grad(critic_objective, has_aux=True)(state.critic)
        c_updates, critic_opt = critic_optimizer.update(c_grads, state.critic_opt, state.critic)
        critic = optax.apply_updates(state.critic, c_updates)

        def actor_objective(a_params):
            pi = actor.apply(a_params, obs_n)
            q_pi = critics.apply(critic, obs_n, pi)[0]
            rl = losses.actor_rl_loss(q_pi, pi, o.action_l2)
            if hooks.demo_term is None:
                return rl, (rl, jnp.zeros(()), jnp.zeros(()))
            total, (bc, kept) = hooks.demo_term(rl, pi, q_pi, batch, lambda x, a: critics.apply(critic, x, a), obs_n,
                                                n_agent)
            return total, (rl, bc, kept)

        (a_loss, (rl, bc, kept)), a_grads = jax.value_and_grad(actor_objective, has_aux=True)(state.actor)
        a_updates, actor_opt_new = actor_optimizer.update(a_grads, state.actor_opt, state.actor)
        actor_new = optax.apply_updates(state.actor, a_updates)
        step_actor = hooks.actor_steps(state) if hooks.actor_steps is not None else jnp.bool_(True)
        pick = lambda new, old: jax.tree.map(lambda a, b: jnp.where(step_actor, a, b), new, old)
        actor_params, actor_opt = pick(actor_new, state.actor), pick(actor_opt_new, state.actor_opt)
        state = state.replace(actor=actor_params, actor_opt=actor_opt, critic=critic, critic_opt=critic_opt,
                              updates=state.updates + 1)
        if hooks.targets_with_actor:  # TD3 moves the targets with each delayed actor step
            moved = polyak(state)
            state = state.replace(actor_target=pick(moved.actor_target, state.actor_target),
                                  critic_target=pick(moved.critic_target, state.critic_target))
        metrics = {"loss": c_loss + a_loss, "critic_loss": c_loss, "actor_loss": rl, "bc_loss": bc,
                   "q_filter_kept": kept, "q_mean": q[0].mean(), "target_mean": target.mean()}
        return (state, shared), metrics

    def polyak(state: OffPolicyState) -> OffPolicyState:
        mix = lambda t, s: o.polyak * t + (1.0 - o.polyak) * s
        return state.replace(actor_target=jax.tree.map(mix, state.actor_target, state.actor),
                             critic_target=jax.tree.map(mix, state.critic_target, state.critic))

    def gradient_steps(state: OffPolicyState, shared: Any, key: jax.Array) -> tuple[OffPolicyState, dict]:
        (state, _), m = jax.lax.scan(update, (state, shared), jax.random.split(key, o.updates))
        return state, m

    def iteration(state: OffPolicyState, shared: Any = demo_buffer if demo_batch else None):
        rng, k_roll, k_disc, k_upd = jax.random.split(state.rng, 4)
        episodes, figures = rollout(state, k_roll)
        # The demonstrator envs only time out, so every stored observation is a real one.
        stats = state.obs_stats.update(episodes["obs"]) if o.normalize_observations else state.obs_stats
        state = state.replace(replay=replay.insert(state.replay, episodes), obs_stats=stats)
        extra = {}
        if hooks.after_store is not None:  # SAIL: the teacher buffer and the discriminator
            state, extra = hooks.after_store(state, episodes, k_disc, norm)
        state, m = gradient_steps(state, shared, k_upd)
        if not hooks.targets_with_actor:  # HER's DDPG moves the targets once per cycle
            state = polyak(state)
        steps = n * horizon
        metrics = {**{k: v.mean() for k, v in figures.items()}, "episodes": jnp.asarray(n, jnp.float32),
                   "target_reward": episodes["reward"].sum() / jnp.maximum(episodes["length"].sum(), 1),
                   **jax.tree.map(jnp.mean, m), **extra}
        return state.replace(rng=rng, iteration=state.iteration + 1, env_steps=state.env_steps + steps), metrics

    def act(state: OffPolicyState, obs: jax.Array) -> jax.Array:
        return actor.apply(state.actor, norm(state.obs_stats, obs))

    shared_default = demo_buffer if demo_batch else None

    def chunk_shared(state: OffPolicyState, shared: Any):
        return jax.lax.scan(lambda s, _: iteration(s, shared), state, None, length=cfg.run.chunk_iterations)

    def chunk(state: OffPolicyState):
        return chunk_shared(state, shared_default)

    def init_seeds(keys: jax.Array) -> OffPolicyState:
        return jax.lax.map(init, keys)  # as PPO's: jit(vmap(init)) hangs on XLA:CPU here

    def train(key: jax.Array):
        state = init(key)
        n_chunks = -(-cfg.iterations // cfg.run.chunk_iterations)
        return jax.lax.scan(lambda s, _: iteration(s), state, None, length=n_chunks * cfg.run.chunk_iterations)

    return OffPolicyTrainer(cfg, init, init_seeds, iteration, chunk, chunk_shared, train, act, rollout,
                            gradient_steps, raw_env, spec, Shared(shared_default))
