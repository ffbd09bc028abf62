"""PPO learns: the pyflags-reach preset reaches a success rate of at least 0.9 within its 1.2M-step budget.

Also: Brax's own PPO trainer runs on our env unchanged (the Brax Env API is honoured).
"""

from __future__ import annotations

import functools

import jax
import numpy as np

from jaxphase.config import load_config
from jaxphase.driver import run_training
from jaxphase.evaluate import evaluate, evaluate_policy
from jaxphase.ppo.train import make_train


def test_ppo_solves_pyflags_reach_within_budget(tmp_path):
    cfg = load_config("configs/pyflags_reach/ppo.yaml")
    assert cfg.ppo.total_steps == 800_000  # the stated budget
    trainer = make_train(cfg)
    untrained = jax.tree.map(lambda x: x[0], jax.jit(trainer.init_seeds)(jax.random.split(jax.random.PRNGKey(0), 1)))
    before = evaluate_policy(trainer, (untrained.params, untrained.obs_stats), episodes=32, seed=5)
    run_training(cfg, tmp_path, show_progress=False)
    after = evaluate(tmp_path, episodes=32, seed=5)
    print(f"success over 32 evaluation episodes: untrained {before.success:.2f}, trained {after.success:.2f}")
    assert before.success < 0.3 and after.success >= 0.9
    assert (tmp_path / "learning_curve.png").stat().st_size > 10_000


def test_brax_ppo_trains_on_our_env():
    from brax.training.agents.ppo import networks as ppo_networks
    from brax.training.agents.ppo import train as brax_ppo

    from envs.pyflags import PyFlags, PyFlagsConfig
    from jaxphase.compat import install_brax_shims

    install_brax_shims()
    env = PyFlags(PyFlagsConfig(horizon=64))
    make = functools.partial(ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=(16,), value_hidden_layer_sizes=(16,))
    _, params, metrics = brax_ppo.train(
        environment=env, num_timesteps=2048, episode_length=64, num_envs=8, unroll_length=8, batch_size=8,
        num_minibatches=2, num_updates_per_batch=1, num_evals=2, num_eval_envs=4, network_factory=make, seed=0,
    )
    assert np.isfinite(float(metrics["eval/episode_reward"]))
    assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(params))
