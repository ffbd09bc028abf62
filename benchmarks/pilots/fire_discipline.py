"""What the clean rule player's edge over the demonstrator is made of: its score against the 0.2-noisy red
with spurious shots and Gaussian steering noise added (docs/results.md, "Why beating the demonstrator is
hard here"). Each row: the rule action, plus with probability p_fire a shot where the rule holds fire, plus
N(0, ang_std^2) and N(0, lin_std^2) on the angular and linear actions; 1,024 episodes of the CPU protocol.

    python benchmarks/pilots/fire_discipline.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from jaxphase.config import load_config  # noqa: E402
from jaxphase.envs_registry import make_env  # noqa: E402
from jaxphase.evaluate import game_score  # noqa: E402

ROWS = [(0.0, 0.0, 0.0), (0.001, 0.0, 0.0), (0.005, 0.0, 0.0), (0.02, 0.0, 0.0), (0.0, 0.2, 0.1), (0.0, 0.4, 0.2),
        (0.005, 0.2, 0.1)]


def score(env, horizon: int, p_fire: float, ang_std: float, lin_std: float, episodes: int = 1024):
    def act(s, k):
        a = env.rule_action(s)
        k1, k2, k3 = jax.random.split(k, 3)
        fire = jnp.where(a[2] > 0.5, 1.0, jax.random.bernoulli(k1, p_fire).astype(a.dtype))
        return jnp.stack([a[0] + ang_std * jax.random.normal(k2), a[1] + lin_std * jax.random.normal(k3), fire])

    keys = jax.random.split(jax.random.PRNGKey(1), episodes)
    sc = np.asarray(jax.jit(jax.vmap(lambda k: game_score(env, act, horizon, k)))(keys))
    return float(sc.mean()), float(sc.std(ddof=1) / math.sqrt(episodes))


def main() -> int:
    cfg = load_config(Path(__file__).resolve().parents[2] / "configs/pyflags/temporal_cpu.yaml")
    env, _ = make_env(cfg.env)
    print("| spurious fire per step | angular std | linear std | score +- s.e. |\n| --- | --- | --- | --- |")
    for p, a, l in ROWS:
        m, se = score(env, cfg.env.horizon, p, a, l)
        print(f"| {p} | {a} | {l} | {m:+.3f} +- {se:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
