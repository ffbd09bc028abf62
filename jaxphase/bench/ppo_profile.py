"""`jaxphase bench ppo --profile`: one PPO iteration split into its phases, each timed as its own program.

The phases are the trainer's own functions (`Trainer.rollout`, `Trainer.sgd`, the network, the normaliser, GAE)
on the shapes of the benchmark's configuration, each jitted alone and timed over `repeats` rounds (median; one call of every phase per round, so a busy spell
of the shared machine slows all alike):

- env step: the rollout's scan with a fixed action (env step, time limit, resets, episode bookkeeping);
- rollout: the trainer's rollout (the above plus the policy's forward and the action draw);
- policy forward: the actor alone over the rollout's observations, one step's (N, obs) batch at a time;
- critic + GAE: the critic once over the (T, N) observations and the bootstrap, then GAE;
- normalisation: merging the rollout into the running statistics;
- epoch permutations: the update_epochs shuffles of the batch (sorts; the iteration draws them before its
  rollout, and XLA:CPU runs them beside it);
- SGD: update_epochs x num_minibatches steps (the minibatch gather, forward, backward, clip, Adam);
  of which forward + backward alone (the same minibatches, no optimiser) and the gather alone;
- dense layers alone (for comparison): the SGD's matmuls and tanh, forward and backward, on the same minibatch
  shapes, with nothing else: what matmuls of these sizes reach on this machine;
- iteration: one whole iteration (a chunk of `chunk_iterations`, divided); "rest" is what the phases above
  leave of it (metrics, schedule, the glue between phases), negative where phases overlap in the iteration;
- iteration, state donated (for comparison): the chunk compiled with `donate_argnums=0`, each call fed the
  last one's state (as is the chunk it is set against, in turns), scaled to the iteration row.

Dense-layer FLOPs are counted from the layer widths (2 * fan_in * fan_out per sample and layer; a backward
pass as two forwards) and set against the f32 matmul peak (a 2048^3 matmul) timed in the same rounds.
"""

from __future__ import annotations

import statistics
import time
from typing import Callable

import jax
import jax.numpy as jnp
import optax

from jaxphase import distributions
from jaxphase.bench.ppo import ppo_config
from jaxphase.ppo.losses import gae
from jaxphase.ppo.rollout import make_rollout


def _dense_flops(widths: tuple[int, ...]) -> int:
    return sum(2 * a * b for a, b in zip(widths[:-1], widths[1:]))


def _timed(programs: dict[str, tuple[Callable, tuple]], repeats: int) -> dict[str, float]:
    """Median seconds of one call of each jitted `fn(*args)`: all compiled and run once first, then timed in
    turn, one call of each per round, so that a busy spell of the machine slows every phase alike."""
    compiled = {name: jax.jit(fn).lower(*args).compile() for name, (fn, args) in programs.items()}
    for name, (_, args) in programs.items():
        jax.block_until_ready(compiled[name](*args))
    times: dict[str, list[float]] = {name: [] for name in programs}
    for _ in range(repeats):
        for name, (_, args) in programs.items():
            t = time.perf_counter()
            jax.block_until_ready(compiled[name](*args))
            times[name].append(time.perf_counter() - t)
    return {name: statistics.median(ts) for name, ts in times.items()}


def _chained(chunks: dict[str, Callable], state, repeats: int) -> dict[str, float]:
    """Median seconds of one call of each compiled `chunk(state) -> (state, metrics)`, each fed its own last
    output (as the driver does), in turns: what donating the state saves, which a fixed argument cannot show."""
    states = {name: jax.tree.map(jnp.copy, state) for name in chunks}
    for name, fn in chunks.items():
        states[name] = jax.block_until_ready(fn(states[name])[0])
    times: dict[str, list[float]] = {name: [] for name in chunks}
    for _ in range(repeats):
        for name, fn in chunks.items():
            t = time.perf_counter()
            states[name] = jax.block_until_ready(fn(states[name])[0])
            times[name].append(time.perf_counter() - t)
    return {name: statistics.median(ts) for name, ts in times.items()}


def _matmul(n: int = 2048):
    a = jax.random.normal(jax.random.PRNGKey(0), (n, n))
    return (lambda x: x @ x), (a,), 2 * n**3


def profile_iteration(task: str = "pyflags", horizon: int = 512, hidden: tuple[int, ...] = (64, 64),
                      num_envs: int = 32, unroll: int = 64, minibatches: int = 4, epochs: int = 4,
                      repeats: int = 20, chunk_iterations: int = 10, peak: float | None = None,
                      say: Callable[[str], None] = print) -> dict:
    """{"phases": {name: {"ms", "share", "gflops", "peak_fraction"}}, ...} for one iteration of our PPO."""
    from brax.envs.wrappers import training as brax_training

    from jaxphase.onpolicy.train import make_train

    cfg = ppo_config(task, horizon * 400, horizon, hidden, num_envs, unroll, minibatches, epochs, chunk_iterations)
    trainer = make_train(cfg)
    sequential = make_train(cfg, shuffle_before_rollout=False)  # the code before 2026-12-24
    p = cfg.ppo
    T, N, B = p.unroll_length, p.num_envs, p.batch_size
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    model = (state.params, state.obs_stats)
    obs_size, spec = trainer.env.observation_size, trainer.action_spec
    actor = _dense_flops((obs_size, *hidden, spec.size))
    critic = _dense_flops((obs_size, *hidden, 1))

    rollout = trainer.rollout
    key = jax.random.PRNGKey(1)
    _, _, _, tr, _ = jax.jit(rollout)(model, state.env_state, state.episodes, state.schedule, key)

    wrapped = brax_training.EpisodeWrapper(trainer.env, episode_length=trainer.env.horizon, action_repeat=1)
    fixed = jnp.zeros((N, spec.size))

    def fixed_action(model, env_state, behaviour, key):
        return fixed, distributions.to_env(fixed, spec), jnp.zeros((N,)), {}, behaviour

    value = lambda m, obs: trainer.apply(m, obs)[3]
    env_only = make_rollout(wrapped, fixed_action, value, N, T, p.gamma)

    def policy_forward(model, obs):
        def step(acc, o):
            means, _, logits = trainer.apply(model, o)[:3]
            return acc + means.sum() + logits.sum(), None
        return jax.lax.scan(step, jnp.zeros(()), obs)[0]

    def critic_gae(model, obs, last_obs, reward, done):
        values = value(model, obs)
        return gae(reward, values, done, value(model, last_obs), p.gamma, p.gae_lambda)

    adv, target = jax.jit(critic_gae)(model, tr["obs"], state.env_state.obs, tr["reward"], tr["done"])
    data = {"obs": tr["obs"], "action": tr["action"], "log_prob": tr["log_prob"], "advantage": adv, "target": target}
    data = jax.tree.map(lambda x: x.reshape((B,) + x.shape[2:]), data)
    k_upd = jax.random.PRNGKey(2)
    perms = jax.jit(trainer.epoch_permutations)(k_upd)
    mb = B // p.num_minibatches

    def gathered(perms, data):  # (epochs, minibatches, mb, ...): the SGD scan's shuffled minibatches
        return jax.vmap(lambda perm: jax.tree.map(
            lambda x: x[perm].reshape((p.num_minibatches, mb) + x.shape[1:]), data))(perms)

    def grads_only(params, stats, schedule, batches):
        def step(acc, mb_data):
            net = lambda prm, obs: trainer.apply((prm, stats), obs)
            (loss, _), g = jax.value_and_grad(trainer.algorithm.loss, has_aux=True)(params, net, mb_data, schedule)
            return acc + loss + optax.tree.norm(g), None
        flat = jax.tree.map(lambda x: x.reshape((-1,) + x.shape[2:]), batches)
        return jax.lax.scan(step, jnp.zeros(()), flat)[0]

    def dense_alone(weights, batches):
        """The SGD's dense layers and nothing else: forward and backward of both tanh towers, same widths,
        same minibatches (the ceiling of matmuls this small on this machine)."""
        def tower(ws, x):
            for w in ws[:-1]:
                x = jnp.tanh(x @ w)
            return x @ ws[-1]

        def step(acc, obs):
            loss = lambda w: tower(w[0], obs).sum() + tower(w[1], obs).sum()
            g = jax.grad(loss)(weights)
            return acc + optax.tree.norm(g), None
        return jax.lax.scan(step, jnp.zeros(()), batches["obs"].reshape((-1, mb, obs_size)))[0]

    widths = lambda out: (obs_size, *hidden, out)
    weights = tuple(tuple(0.1 * jax.random.normal(jax.random.PRNGKey(i), (a, b))
                          for i, (a, b) in enumerate(zip(widths(o)[:-1], widths(o)[1:]))) for o in (spec.size, 1))

    def chunk(state):
        return trainer.chunk(state)

    batches = jax.jit(gathered)(perms, data)
    say(f"profile of one iteration ({task}: {N} envs x {T} steps = {B} transitions, {p.num_minibatches} "
        f"minibatches x {p.update_epochs} epochs, network {tuple(hidden)}; median of {repeats})")
    matmul, matmul_args, matmul_flops = _matmul()
    programs = {
        "env step": (env_only, (model, state.env_state, state.episodes, state.schedule, key)),
        "rollout": (rollout, (model, state.env_state, state.episodes, state.schedule, key)),
        "policy forward": (policy_forward, (model, tr["obs"])),
        "critic + GAE": (critic_gae, (model, tr["obs"], state.env_state.obs, tr["reward"], tr["done"])),
        "normalisation": (lambda s, o: s.update(o), (state.obs_stats, tr["obs"])),
        "epoch permutations": (trainer.epoch_permutations, (k_upd,)),
        "SGD": (trainer.sgd, (state.params, state.opt_state, state.obs_stats, state.schedule, data, perms)),
        "SGD forward + backward": (grads_only, (state.params, state.obs_stats, state.schedule, batches)),
        "SGD minibatch gather": (gathered, (perms, data)),
        "dense layers alone": (dense_alone, (weights, batches)),
        "iteration": (chunk, (state,)),
        "iteration, shuffles drawn in the SGD loop": (sequential.chunk, (state,)),
        "matmul peak": (matmul, matmul_args),
    }
    sec = _timed(programs, repeats)
    fresh = lambda: jax.tree.map(jnp.copy, state)
    kept = jax.jit(chunk).lower(fresh()).compile()
    donated = jax.jit(chunk, donate_argnums=0).lower(fresh()).compile()
    chained = _chained({"kept": kept, "donated": donated}, state, repeats)
    sec["iteration, state donated"] = chained["donated"] * sec["iteration"] / chained["kept"]  # on the same scale
    sec["iteration"] /= chunk_iterations
    sec["iteration, shuffles drawn in the SGD loop"] /= chunk_iterations
    sec["iteration, state donated"] /= chunk_iterations
    peak = peak if peak is not None else matmul_flops / sec.pop("matmul peak")
    sec.pop("matmul peak", None)
    flops = {
        "rollout": B * actor,
        "policy forward": B * actor,
        "critic + GAE": (B + N) * critic,
        "SGD": p.update_epochs * B * 3 * (actor + critic),
        "SGD forward + backward": p.update_epochs * B * 3 * (actor + critic),
        "dense layers alone": p.update_epochs * B * 3 * (actor + critic),
    }
    flops["iteration"] = flops["rollout"] + flops["critic + GAE"] + flops["SGD"]
    flops["iteration, shuffles drawn in the SGD loop"] = flops["iteration, state donated"] = flops["iteration"]
    # the permutations are sorted beside the rollout (Trainer.epoch_permutations), so "rest" may be negative:
    # the phases run one after another here add up to more than the iteration that overlaps them
    in_iteration = ("epoch permutations", "rollout", "critic + GAE", "normalisation", "SGD")
    sec["rest"] = sec["iteration"] - sum(sec[k] for k in in_iteration)
    total = sec["iteration"]
    phases = {}
    for name, s in sec.items():
        row = {"ms": 1e3 * s, "share": s / total}
        if name in flops:
            row["gflops"] = flops[name] / s / 1e9
            row["peak_fraction"] = flops[name] / s / peak
        phases[name] = row
    return {"env": task, "batch": B, "num_envs": N, "unroll_length": T, "minibatches": p.num_minibatches,
            "epochs": p.update_epochs, "hidden": list(hidden), "matmul_peak_gflops": peak / 1e9,
            "steps_per_s": B / total, "shuffle_first_speedup": sec["iteration, shuffles drawn in the SGD loop"] / total,
            "donation_speedup": chained["kept"] / chained["donated"],
            "phases": phases}



INDENT = {"policy forward", "SGD forward + backward", "SGD minibatch gather", "env step"}
BESIDE = {"dense layers alone", "iteration, shuffles drawn in the SGD loop", "iteration, state donated"}  # not part of the iteration's sum


def format_profile(r: dict) -> str:
    lines = [f"{r['env']}: one iteration = {r['num_envs']} x {r['unroll_length']} transitions, {r['minibatches']} "
             f"minibatches x {r['epochs']} epochs, {r['steps_per_s']:,.0f} env steps/s; f32 matmul peak "
             f"{r['matmul_peak_gflops']:.1f} GFLOP/s",
             f"  {'phase':52} {'ms':>8} {'of iter.':>9} {'GFLOP/s':>9} {'of peak':>8}"]
    order = ["epoch permutations", "rollout", "env step", "policy forward", "critic + GAE", "normalisation", "SGD",
             "SGD forward + backward", "SGD minibatch gather", "rest", "iteration", "dense layers alone",
             "iteration, shuffles drawn in the SGD loop", "iteration, state donated"]
    for name in order:
        row = r["phases"][name]
        label = ("  of which " if name in INDENT else "(for comparison) " if name in BESIDE else "") + name
        g = f"{row['gflops']:9.2f} {100 * row['peak_fraction']:7.1f}%" if "gflops" in row else f"{'-':>9} {'-':>8}"
        lines.append(f"  {label:52} {row['ms']:8.2f} {100 * row['share']:8.1f}% {g}")
    lines.append(f"  shuffles drawn before the rollout (batched, sorted beside it): {r['shuffle_first_speedup']:.2f}x the "
                 f"iteration that draws them in its SGD loop (same numbers)")
    lines.append(f"  the train state donated to each chunk call (chained, as the driver calls it): "
                 f"{r['donation_speedup']:.2f}x the chunk that keeps its input")
    return "\n".join(lines)
