"""The warm-start pilots of docs/results.md ("The warm start"): behaviour cloning alone against BC + DAgger.

    python benchmarks/pilots/warm_start_pilots.py [--only NAME,NAME] [--seeds 2]

Each variant pretrains `--seeds` seeds on the same demonstrations (reward.demo_episodes of the rule player,
collected once per variant with the same key) with `jaxphase.pretrain` and prints the held-out action error
and the clone's per-step success with its mean action over 128 episodes per seed (for DAgger, before each
round and at the end). Base config: configs/fetch-pick-and-place/reward_warm_cpu.yaml.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import numpy as np

from jaxphase.config import load_config
from jaxphase.onpolicy.train import make_train
from jaxphase.pretrain import pretrain_seeds

BASE = "configs/fetch-pick-and-place/reward_warm_cpu.yaml"
NO_DAGGER = ["pretrain.dagger_rounds=0"]
VARIANTS = {
    "bc raw obs": NO_DAGGER + ["ppo.normalize_observations=false", "pretrain.log_std=-1.0"],
    "bc normalised 6000 steps": NO_DAGGER + ["pretrain.bc_steps=6000", "pretrain.value_steps=0"],
    "bc + 4 dagger rounds": ["pretrain.value_steps=0", "pretrain.dagger_episodes=256"],
}


def mode_success(trainer, state, episodes: int = 128) -> list[float]:
    from jaxphase import distributions
    from jaxphase.networks import ActorCritic

    cfg, env, spec = trainer.config, trainer.env, trainer.action_spec

    def one(model):
        def episode(k):
            def step(s, _):
                x = model[1].normalize(s.obs) if cfg.ppo.normalize_observations else s.obs
                means, log_std, logits = trainer.network.apply(model[0], x, method=ActorCritic.policy)
                nxt = env.step(s, distributions.to_env(distributions.mode(means, log_std, logits), spec))
                return nxt, nxt.metrics["step_success"]

            return jax.lax.scan(step, env.reset(k), None, length=env.horizon)[1]

        return jax.vmap(episode)(jax.random.split(jax.random.PRNGKey(5), episodes)).mean()

    return [float(x) for x in np.asarray(jax.jit(lambda m: jax.lax.map(one, m))((state.params, state.obs_stats)))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help="comma-separated variant names")
    ap.add_argument("--seeds", type=int, default=2)
    args = ap.parse_args()
    names = [n.strip() for n in args.only.split(",")] if args.only else list(VARIANTS)
    for name in names:
        cfg = load_config(BASE, [f"run.seeds={args.seeds}"] + VARIANTS[name])
        trainer = make_train(cfg)
        state = jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), args.seeds))
        t0 = time.perf_counter()
        state, m = pretrain_seeds(trainer, state, trainer.demonstrations, cfg.pretrain, cfg.run.seed)
        row = {"variant": name, "heldout_action_mse": round(m["heldout_action_mse_after"], 4),
               "mode_success_per_seed": [round(x, 3) for x in mode_success(trainer, state)],
               "dagger_step_success": m.get("dagger_step_success"), "wall_s": round(time.perf_counter() - t0)}
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
