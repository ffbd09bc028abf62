"""Can XLA:CPU overlap a host-bound rollout with gradient steps? (the lever of docs/benchmarks.md, off-policy)

    python benchmarks/pilots/overlap_probe.py [--repeats 5] [--sleep-ms 2] [--steps 100] [--updates 40]
    python benchmarks/pilots/overlap_probe.py --workload her [--repeats 5]   # rounds of the four schedules in turn

`--workload her` times the real cycle of `jaxphase bench offpolicy` (our DDPG + HER on FetchPickAndPlace, the
MuJoCo C backend, 2 envs x 50 steps then 40 gradient steps of batch 256): the trainer's own `rollout` and
`gradient_steps`, each jitted alone, then one after the other and from two Python threads (what an
asynchronous actor-learner would get: the actor playing with last cycle's parameters while the learner
trains). It prints the env steps/s each schedule implies for the cycle.

The default workload is a stand-in for one HER cycle: a "rollout" scan of `--steps` steps whose body is a host callback that sleeps
`--sleep-ms` (the MuJoCo C call of a batch-2 env is latency, not compute) and an "updates" scan of `--updates`
dense steps (256 x 1024 @ 1024 x 1024, tanh). Timed, median of `--repeats` after a warm-up:
  each alone; both in one jitted program (independent of each other); both dispatched back to back from one
  thread; both from two Python threads. Prints each time and its ratio to the sum of the two alone
(1.0: they ran one after the other; max/sum: fully overlapped).
"""

from __future__ import annotations

import argparse
import threading
import time

import jax
import jax.numpy as jnp
import numpy as np


def make(sleep_s: float, steps: int, updates: int):
    def host(x):
        time.sleep(sleep_s)
        return np.asarray(x)

    def rollout(x):
        def step(c, _):
            return jax.pure_callback(host, jax.ShapeDtypeStruct(c.shape, c.dtype), c) + 1.0, None

        return jax.lax.scan(step, x, None, length=steps)[0]

    def grad_steps(w):
        return jax.lax.scan(lambda c, _: (jnp.tanh(c @ w), None), jnp.ones((256, w.shape[0])), None, length=updates)[0]

    return jax.jit(rollout), jax.jit(grad_steps), jax.jit(lambda x, w: (rollout(x), grad_steps(w)))


def make_her():
    """The bench's real cycle, split: (rollout(state, key), gradient_steps(state, shared, key), state, shared,
    env steps per cycle)."""
    from jaxphase.bench.offpolicy import CYCLE, ours_config
    from jaxphase.offpolicy.train import make_train

    trainer = make_train(ours_config(10 * CYCLE))
    state = trainer.init(jax.random.PRNGKey(0))
    state = jax.jit(trainer.iteration)(state)[0]  # a stored cycle, so the gradient steps sample real episodes
    roll = jax.jit(trainer.rollout)

    def learner(s, shared, key):  # what a learner thread hands back: parameters, not a copy of the 1M replay
        s, metrics = trainer.gradient_steps(s, shared, key)
        return (s.actor, s.critic, s.actor_opt, s.critic_opt), metrics

    return roll, jax.jit(learner), state, trainer.algorithm.shared, CYCLE


def her_times(repeats: int) -> tuple[dict, int]:
    roll, grad, state, shared, cycle = make_her()
    key = jax.random.PRNGKey(1)
    run_roll = lambda: jax.block_until_ready(roll(state, key))
    run_grad = lambda: jax.block_until_ready(grad(state, shared, key))

    def threads():
        t = threading.Thread(target=run_roll)
        t.start()
        run_grad()
        t.join()

    schedules = {"rollout alone": run_roll, "updates alone": run_grad,
                 "one after the other": lambda: (run_roll(), run_grad()), "two threads": threads}
    for fn in schedules.values():
        fn()
    # Rounds of all four in turn, so the machine's drift hits each schedule alike; medians over rounds.
    rounds = {name: [] for name in schedules}
    for _ in range(repeats):
        for name, fn in schedules.items():
            t0 = time.perf_counter()
            fn()
            rounds[name].append(time.perf_counter() - t0)
    times = {name: float(np.median(ts)) for name, ts in rounds.items()}
    times["paired ratio"] = float(np.median(np.array(rounds["two threads"]) / np.array(rounds["one after the other"])))
    return times, cycle


def median_time(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sleep-ms", type=float, default=2.0)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--updates", type=int, default=40)
    ap.add_argument("--workload", choices=("stand-in", "her"), default="stand-in")
    args = ap.parse_args(argv)
    if args.workload == "her":
        times, cycle = her_times(args.repeats)
        total = times["rollout alone"] + times["updates alone"]
        print(f"jax {jax.__version__}, {jax.devices()[0].platform}; the HER cycle of `jaxphase bench offpolicy`, "
              f"{cycle} env steps; sum of the two alone {total:.3f} s")
        ratio = times.pop("paired ratio")
        for name, t in times.items():
            print(f"{name:22s} {t:.3f} s   / sum {t / total:.2f}   -> {cycle / t:6.0f} env steps/s per cycle")
        print(f"two threads / one after the other, median of the {args.repeats} rounds' ratios: {ratio:.2f}")
        return 0
    roll, upd, both = make(args.sleep_ms / 1000.0, args.steps, args.updates)
    x, w = jnp.ones((4,)), jnp.full((1024, 1024), 1e-3)

    def threads():
        out = {}
        t = threading.Thread(target=lambda: out.setdefault("r", jax.block_until_ready(roll(x))))
        t.start()
        jax.block_until_ready(upd(w))
        t.join()

    times = {"rollout alone": median_time(lambda: jax.block_until_ready(roll(x)), args.repeats),
             "updates alone": median_time(lambda: jax.block_until_ready(upd(w)), args.repeats)}
    total = times["rollout alone"] + times["updates alone"]
    times["one program"] = median_time(lambda: jax.block_until_ready(both(x, w)), args.repeats)
    times["two dispatches, one thread"] = median_time(lambda: jax.block_until_ready((roll(x), upd(w))), args.repeats)
    times["two threads"] = median_time(threads, args.repeats)
    print(f"jax {jax.__version__}, {jax.devices()[0].platform}; sum of the two alone {total:.3f} s, "
          f"max {max(times['rollout alone'], times['updates alone']):.3f} s")
    for name, t in times.items():
        print(f"{name:28s} {t:.3f} s   / sum {t / total:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
