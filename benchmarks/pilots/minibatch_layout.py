"""Does PPO's SGD run faster on features-major minibatches (`ppo.minibatch_layout`)?

A (512, 136) @ (136, 64) layer on XLA:CPU runs slower than the same layer computed as kernel^T @ x on
(136, 512) data. This pilot measures, in turns in one process (one call of each program a round; medians and
the median of the rounds' paired ratios), on the settings of `jaxphase bench ppo` (32 envs x 64 steps, 4
minibatches x 4 epochs, (64, 64) tanh actor and critic, observation normalisation):

- the dense layers alone: the two tanh towers' forward and backward over the 16 minibatches, on
  (minibatch, obs) data and on (obs, minibatch) data, nothing else;
- the trainer's SGD phase (`Trainer.sgd`) with each layout;
- one whole iteration (`Trainer.chunk` of 10, divided by 10) with each layout.

It also prints how far apart the two layouts' parameters are after one chunk (float rounding only), and with
`--hlo` every matmul of the two compiled SGD programs: its output shape, contracting dimensions and whether
XLA:CPU runs it through YNNPACK (a `__ynn_fusion`) or its own dot (Eigen), and its transposes: to see whether
XLA kept the features-major layout the program asks for.

    python benchmarks/pilots/minibatch_layout.py [--env pyflags|pyflags-reach] [--rounds 30] [--hlo]
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import statistics
import time

import jax
import jax.numpy as jnp

from jaxphase.bench.ppo import ppo_config
from jaxphase.onpolicy.train import make_train
from jaxphase.ppo.losses import gae


def dense_towers(features_major: bool):
    def tower(ws, x):
        for w, b in ws[:-1]:
            x = jnp.tanh(w.T @ x + b[:, None]) if features_major else jnp.tanh(x @ w + b)
        w, b = ws[-1]
        return w.T @ x + b[:, None] if features_major else x @ w + b

    def run(weights, batches):
        def step(acc, x):
            loss = lambda w: tower(w[0], x).sum() + tower(w[1], x).sum()
            return acc + sum(jnp.sum(g) for g in jax.tree.leaves(jax.grad(loss)(weights))), None
        return jax.lax.scan(step, jnp.zeros(()), batches)[0]
    return run


def matmuls(hlo: str) -> list[tuple[str, str, str]]:
    """(library, output shape, contracting dims) of every dot in an optimised HLO module's text."""
    ynn = set(re.findall(r"calls=%(\S+?),.*__ynn_fusion", hlo))
    out, computation = [], None
    for line in hlo.splitlines():
        head = re.match(r"^%?(\S+) \(.*\) -> .* \{$", line)
        if head:
            computation = head.group(1)
        if " dot(" in line:
            shape = re.search(r"= (f32\[[0-9,]*\])", line).group(1)
            dims = re.search(r"lhs_contracting_dims=\{(\d+)\}, rhs_contracting_dims=\{(\d+)\}", line).groups()
            out.append(("YNNPACK" if computation in ynn else "XLA dot", shape, f"lhs {dims[0]}, rhs {dims[1]}"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="pyflags", choices=["pyflags", "pyflags-reach"])
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--hlo", action="store_true", help="list the matmuls of both compiled SGD programs")
    args = ap.parse_args()

    base = ppo_config(args.env, 512 * 400, 512, (64, 64), 32, 64, 4, 4, 10)
    programs, params_after = {}, {}
    for layout in ("batch_major", "features_major"):
        cfg = dataclasses.replace(base, ppo=dataclasses.replace(base.ppo, minibatch_layout=layout))
        trainer, p = make_train(cfg), cfg.ppo
        state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
        model = (state.params, state.obs_stats)
        _, _, _, tr, _ = jax.jit(trainer.rollout)(model, state.env_state, state.episodes, state.schedule,
                                                   jax.random.PRNGKey(1))
        values, last = trainer.apply(model, tr["obs"])[3], trainer.apply(model, state.env_state.obs)[3]
        adv, target = gae(tr["reward"], values, tr["done"], last, p.gamma, p.gae_lambda)
        data = {"obs": tr["obs"], "action": tr["action"], "log_prob": tr["log_prob"], "advantage": adv,
                "target": target}
        data = jax.tree.map(lambda x: x.reshape((p.batch_size,) + x.shape[2:]), data)
        perms = jax.jit(trainer.epoch_permutations)(jax.random.PRNGKey(2))
        sgd_args = (state.params, state.opt_state, state.obs_stats.update(tr["obs"]), state.schedule, data, perms)
        programs[f"SGD, {layout}"] = (jax.jit(trainer.sgd).lower(*sgd_args).compile(), sgd_args, 1)
        if args.hlo:
            found = matmuls(programs[f"SGD, {layout}"][0].as_text())
            print(f"SGD, {layout}: {len(found)} matmuls, {sum(f[0] == 'YNNPACK' for f in found)} through YNNPACK")
            for library, shape, dims in found:
                print(f"  {library:8} {shape:14} contracting {dims}")
            moved = re.findall(r"= (f32\[[0-9,]*\]\{[0-9,]*\}) transpose\(", programs[f"SGD, {layout}"][0].as_text())
            print(f"  transposes: {len(moved)} {sorted(set(moved))}")
        chunk = jax.jit(trainer.chunk).lower(state).compile()
        programs[f"iteration, {layout}"] = (chunk, (state,), cfg.run.chunk_iterations)
        params_after[layout] = chunk(state)[0].params
        if layout == "batch_major":
            obs = data["obs"].reshape((-1, p.batch_size // p.num_minibatches, data["obs"].shape[-1]))
            obs = jnp.concatenate([obs] * p.update_epochs)  # the 16 minibatch steps
            widths = [obs.shape[-1], 64, 64]
            keys = iter(jax.random.split(jax.random.PRNGKey(3), 8))
            weights = tuple(
                [(0.1 * jax.random.normal(next(keys), (a, b)), jnp.zeros(b)) for a, b in zip(widths[:-1], widths[1:])]
                + [(0.1 * jax.random.normal(next(keys), (64, out)), jnp.zeros(out))] for out in (3, 1))
            for fm, x in ((False, obs), (True, jnp.swapaxes(obs, 1, 2))):
                name = f"dense layers alone, {'features_major' if fm else 'batch_major'}"
                programs[name] = (jax.jit(dense_towers(fm)).lower(weights, x).compile(), (weights, x), 1)

    for fn, a, _ in programs.values():
        jax.block_until_ready(fn(*a))
    times = {name: [] for name in programs}
    for _ in range(args.rounds):
        for name, (fn, a, per) in programs.items():
            t = time.perf_counter()
            jax.block_until_ready(fn(*a))
            times[name].append((time.perf_counter() - t) / per)

    print(f"{args.env}: 32 envs x 64 steps, 4 minibatches x 4 epochs, (64, 64) tanh; {args.rounds} rounds in turns")
    print(f"  {'program':40} {'batch_major ms':>15} {'features_major ms':>18} {'speed-up (paired median)':>25}")
    for what in ("dense layers alone", "SGD", "iteration"):
        b, f = times[f"{what}, batch_major"], times[f"{what}, features_major"]
        ratio = statistics.median(x / y for x, y in zip(b, f))
        print(f"  {what:40} {1e3 * statistics.median(b):15.2f} {1e3 * statistics.median(f):18.2f} {ratio:24.3f}x")
    apart = max(float(jnp.abs(x - y).max()) for x, y in zip(jax.tree.leaves(params_after["batch_major"]),
                                                           jax.tree.leaves(params_after["features_major"])))
    print(f"  parameters after one chunk of 10 iterations, the two layouts at most {apart:.2e} apart")


if __name__ == "__main__":
    main()
