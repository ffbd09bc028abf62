"""PPO learns: the pyflags-reach preset reaches a success rate of at least 0.9 within its 800k-step budget.
(Brax's own trainers on our envs: tests/test_brax_trainers.py.)
"""

from __future__ import annotations

import jax
import numpy as np
import pytest

from jaxphase.config import load_config
from jaxphase.driver import run_training
from jaxphase.evaluate import evaluate, evaluate_policy
from jaxphase.onpolicy.train import make_train


# full_opt: 800k env steps of execution, which the optimised program runs faster than the suite's -O0 one
# (51 s -> 40 s measured in place, 2026-12-25); the budget is also checked as users compile it
@pytest.mark.full_opt
def test_ppo_solves_pyflags_reach_within_budget(tmp_path):
    cfg = load_config("configs/pyflags-reach/ppo.yaml")
    assert cfg.ppo.total_steps == 800_000  # the stated budget
    trainer = make_train(cfg)
    untrained = jax.tree.map(lambda x: x[0], jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), 1)))
    before = evaluate_policy(trainer, (untrained.params, untrained.obs_stats), episodes=32, seed=5)
    run_training(cfg, tmp_path, show_progress=False)
    after = evaluate(tmp_path, episodes=32, seed=5)
    print(f"success over 32 evaluation episodes: untrained {before.success:.2f}, trained {after.success:.2f}")
    assert before.success < 0.3 and after.success >= 0.9
    assert (tmp_path / "learning_curve.png").stat().st_size > 10_000
