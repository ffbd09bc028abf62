"""Temporal phasing on gymnax's MountainCarContinuous-v0, with a few-line energy-pumping rule as the
demonstrator (noise 0.5): our default TP, TP with its imitation annealed after beta 1, the appendix's TP and PPO,
all at the same budget, and the noisy rule itself (docs/results.md, "Your own env"). One command:

    python examples/mountaincar_temporal.py [--seeds 4] [--steps 1000000] [--out runs/mountaincar] [--results DIR]
    python examples/mountaincar_temporal.py --smoke      # seconds: checks the pipeline (the test suite runs it)

Every row trains the same seeds for the same env steps (one `jaxphase train`-style run each, through
`jaxphase.driver.run_training` with the env and demonstrator given in Python). The policy alone (its mean
action) then plays 64 episodes per seed (256 at 4 seeds), and the noisy rule 1,024. Writes
mountaincar-temporal.json into `--out` (`--results` to write elsewhere; the committed one is in docs/results,
which it overwrites only with `--force`): per row `policy_return`,
`policy_return_se`, `policy_goal_rate` (and per seed), at the top `demonstrator_return`,
`demonstrator_return_se`, `demonstrator_goal_rate`. Needs the optional extra gymnax (`pip install -e .[gymnax]`).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from envs.adapters import GymnaxEnv, WithHorizon  # noqa: E402
from envs.contract import Demonstrator, EpisodeMetrics  # noqa: E402

ENV_ID = "MountainCarContinuous-v0"
NOISE = 0.5
JITTER = 0.1


def energy_pumping(obs: jax.Array) -> jax.Array:
    """The rule: push the way the car is moving (velocity obs[1]), so every swing climbs higher."""
    return jnp.where(obs[1] >= 0.0, 1.0, -1.0)[None]


def noisy_rule(noise: float = NOISE, jitter: float = JITTER) -> Demonstrator:
    """With probability `noise` a uniform action in [-1, 1], else the rule's plus N(0, jitter^2); log q is that
    mixture's density. Its label is the clean rule."""

    def act(state, key):
        k_mask, k_uniform, k_jitter = jax.random.split(key, 3)
        rule = energy_pumping(state.obs)
        action = jnp.where(jax.random.uniform(k_mask) < noise, jax.random.uniform(k_uniform, (1,), minval=-1.0,
                                                                                  maxval=1.0),
                           rule + jitter * jax.random.normal(k_jitter, (1,)))
        gauss = jnp.exp(-0.5 * ((action - rule) / jitter) ** 2) / (jitter * jnp.sqrt(2.0 * jnp.pi))
        return action, jnp.sum(jnp.log((1.0 - noise) * gauss + noise * 0.5 * (jnp.abs(action) <= 1.0)))

    return Demonstrator(act=act, label=lambda state: energy_pumping(state.obs),
                        settings={"noise": noise, "jitter": jitter})


class MountainCar(WithHorizon):
    """gymnax's env through the adapter, with the goal as the success metric: MountainCar terminates only at
    the goal, so a termination is a success."""

    def __init__(self, horizon: int | None = None):
        env = GymnaxEnv(ENV_ID)
        super().__init__(env, horizon or env.horizon,
                         EpisodeMetrics(success="goal", headline="episode_score"))

    def reset(self, rng):
        state = self.env.reset(rng)
        return state.replace(metrics={"goal": jnp.zeros(())})

    def step(self, state, action):
        nxt = self.env.step(state, action)
        return nxt.replace(metrics={"goal": nxt.done})


# The rows, all at the same budget and seeds: our default TP (2 x BC toward the rule's action on every step), the
# same with the imitation annealed to 0 over 100 iterations once beta is 1 (temporal.imitation_decay, the PyFlags
# option "TP V1 anneal"; 100 of this budget's 244 iterations), the appendix's TP (importance-sampled loss on the
# demonstrator's steps, no rule label), and PPO.
ROWS = {"TP V1": ("temporal", {}),
        "TP V1 anneal": ("temporal", {"imitation_decay": "after_beta_1", "imitation_decay_iterations": 100}),
        "TP V1 appendix": ("temporal", {"demo_loss": "is", "imitation_coef": 0.1, "bc_target": "taken",
                                        "imitation_steps": "demo"}),
        "PPO": ("ppo", None)}


def config(method: str, steps: int, seeds: int, smoke: bool, temporal: dict | None = None):
    from jaxphase.config import config_from_dict

    raw = {"method": method, "env": {"gymnax": ENV_ID}, "network": {"hidden": [64, 64]},
           "ppo": {"total_steps": steps, "num_envs": 16, "unroll_length": 256, "num_minibatches": 4,
                   "update_epochs": 4, "learning_rate": 0.0003, "gamma": 0.99, "gae_lambda": 0.95, "ent_coef": 0.0},
           "run": {"seeds": seeds, "chunk_iterations": 10, "checkpoint_every": 5, "eval_episodes": 4}}
    if method == "temporal":  # our default TP's options (configs/pyflags/temporal_cpu.yaml), sized for this task
        raw["temporal"] = {"demo_noise": NOISE, "demo_jitter": JITTER, "window": 16, "threshold": 0.0,
                           "alpha": 0.1, "demo_loss": "bc", "imitation_coef": 2.0, "bc_target": "rule",
                           "imitation_steps": "all", **(temporal or {})}
    if smoke:
        raw["ppo"].update({"total_steps": 2 * 4 * 64, "num_envs": 4, "unroll_length": 64, "num_minibatches": 2,
                           "update_epochs": 1})
        raw["run"].update({"chunk_iterations": 2, "checkpoint_every": 1, "eval_episodes": 1})
        raw["network"]["hidden"] = [16, 16]
    return config_from_dict(raw)


def play(env, act, episodes: int, key: jax.Array, jit: bool = True):
    """(return, reached the goal) of each of `episodes` full episodes of `act(state, key) -> action`
    (`jit=False`: the traced arrays, for a caller that vmaps and jits it)."""

    def episode(k):
        k_reset, k_play = jax.random.split(k)

        def body(carry, k_step):
            s, done = carry
            nxt = env.step(s, act(s, k_step))
            alive = 1.0 - done
            return (nxt, jnp.maximum(done, nxt.done)), (nxt.reward * alive, nxt.done * alive)

        _, (r, goal) = jax.lax.scan(body, (env.reset(k_reset), jnp.zeros(())), jax.random.split(k_play, env.horizon))
        return r.sum(), goal.max()

    run = jax.vmap(episode)
    if not jit:
        return run(jax.random.split(key, episodes))
    returns, goals = jax.jit(run)(jax.random.split(key, episodes))
    return np.asarray(returns), np.asarray(goals)


def policy_rows(cfg, out: Path, env, demonstrator, episodes: int) -> dict:
    """Train `cfg` into `out`, then play each seed's policy alone (its mean action)."""
    from jaxphase.driver import run_training
    from jaxphase.runs import make_trainer, restore_latest

    if out.exists():
        shutil.rmtree(out)  # a fresh run each time the command runs (the JSON is the record)
    t0 = time.perf_counter()
    run_training(cfg, out, env=env, demonstrator=demonstrator if cfg.method == "temporal" else None,
                 show_progress=False)
    wall = time.perf_counter() - t0
    trainer = make_trainer(cfg, env=env, demonstrator=demonstrator if cfg.method == "temporal" else None)
    _, state = restore_latest(out, cfg, trainer)

    def seed_play(model, key):  # one seed's policy alone (its mean action), every episode in one program
        return play(env, lambda s, k: trainer.act_with(model, s.obs, k), episodes, key, jit=False)

    keys = jax.vmap(lambda s: jax.random.PRNGKey(1000 + s))(jnp.arange(cfg.run.seeds))
    all_returns, all_goals = jax.jit(jax.vmap(seed_play))(trainer.policy_model(state), keys)
    returns, goals = list(np.asarray(all_returns)), list(np.asarray(all_goals))
    per_seed = [float(r.mean()) for r in returns]
    flat = np.concatenate(returns)
    episode_se = float(flat.std(ddof=1) / math.sqrt(flat.size))
    seed_se = float(np.std(per_seed, ddof=1) / math.sqrt(len(per_seed))) if len(per_seed) > 1 else 0.0
    return {"policy_return": float(flat.mean()), "policy_return_se": max(episode_se, seed_se),
            "policy_return_per_seed": per_seed, "policy_goal_rate": float(np.concatenate(goals).mean()),
            "policy_goal_rate_per_seed": [float(g.mean()) for g in goals], "episodes": int(flat.size),
            "wall_s": round(wall, 1)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--steps", type=int, default=1_000_000, help="env steps per seed, every row")
    parser.add_argument("--out", default="runs/mountaincar")
    parser.add_argument("--results", default=None, help="where the JSON goes (default: --out)")
    parser.add_argument("--force", action="store_true", help="overwrite a result file committed to git")
    parser.add_argument("--smoke", action="store_true")
    args = parser.parse_args(argv)
    if args.seeds < 1 or args.steps < 1:
        print("mountaincar_temporal: --seeds and --steps must be >= 1", file=sys.stderr)
        return 2
    try:
        import gymnax  # noqa: F401
    except ImportError:
        print("mountaincar_temporal: needs gymnax: pip install -e '.[gymnax]'", file=sys.stderr)
        return 2
    from jaxphase.config import ConfigError
    from jaxphase.reproduce.outputs import refuse_overwrite

    results = Path(args.results or args.out)
    path = results / ("mountaincar-temporal" + ("-smoke" if args.smoke else "") + ".json")
    try:
        refuse_overwrite([path], args.force)  # before any training
    except ConfigError as err:
        print(f"mountaincar_temporal: error: {err}", file=sys.stderr)
        return 2
    out, episodes = Path(args.out), (4 if args.smoke else 64)
    env, demonstrator = MountainCar(horizon=64 if args.smoke else None), noisy_rule()
    rows = {}
    for name, (method, temporal) in ROWS.items():
        print(f"[{len(rows) + 1}/{len(ROWS)}] {name}: {args.seeds} seeds x {args.steps:,} steps", file=sys.stderr,
              flush=True)
        rows[name] = policy_rows(config(method, args.steps, args.seeds, args.smoke, temporal),
                                 out / name.lower().replace(" ", "-"), env, demonstrator, episodes)
        r = rows[name]
        print(f"    policy alone: return {r['policy_return']:.1f} +- {r['policy_return_se']:.1f}, goal "
              f"{r['policy_goal_rate']:.3f} ({r['wall_s']} s)", file=sys.stderr, flush=True)
    demo_returns, demo_goals = play(env, lambda s, k: demonstrator.act(s, k)[0], 16 * episodes,
                                   jax.random.PRNGKey(7))
    summary = {
        "command": "python examples/mountaincar_temporal.py" + (" --smoke" if args.smoke else "")
                   + f" --seeds {args.seeds} --steps {args.steps}",
        "env": f"gymnax {ENV_ID}", "seeds": args.seeds, "steps_per_seed": args.steps, "demo_noise": NOISE,
        "demonstrator_return": float(demo_returns.mean()),
        "demonstrator_return_se": float(demo_returns.std(ddof=1) / math.sqrt(demo_returns.size)),
        "demonstrator_goal_rate": float(demo_goals.mean()), "demonstrator_episodes": int(demo_returns.size),
        "rows": rows,
        "definitions": {"policy_return_se": "the larger of the episodes' standard error and the seeds' (of the "
                                            "per-seed means)",
                        "policy_goal_rate": "share of the policy's episodes (mean action) that reach the goal"},
    }
    for row in rows.values():
        row["beats_noisy_rule_by_2_se"] = bool(row["policy_return"] - summary["demonstrator_return"]
                                               > 2 * math.hypot(row["policy_return_se"], summary["demonstrator_return_se"]))
    tp = rows["TP V1"]
    summary["targets"] = {"tp_goal_rate_at_least_0.9": tp["policy_goal_rate"] >= 0.9,
                          "tp_beats_noisy_rule_by_2_se": tp["beats_noisy_rule_by_2_se"]}
    print(f"noisy rule: return {summary['demonstrator_return']:.1f} +- {summary['demonstrator_return_se']:.1f}, "
          f"goal {summary['demonstrator_goal_rate']:.3f}", file=sys.stderr)
    results.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(summary, indent=1))
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
