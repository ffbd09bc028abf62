"""The examples/ (issue 39) at smoke size: gymnax MountainCarContinuous with an energy-pumping rule (TP, PPO,
the noisy rule, one command), and an env written from scratch trained with TP through the YAML entry point."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxphase.cli import main as jaxphase_main
from jaxphase.logs import read_metrics

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"example_{name}", ROOT / "examples" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_the_energy_pumping_rule_and_its_log_q_by_hand():
    mc = _load("mountaincar_temporal")
    np.testing.assert_array_equal(mc.energy_pumping(jnp.asarray([-0.5, 0.01])), [1.0])
    np.testing.assert_array_equal(mc.energy_pumping(jnp.asarray([-0.5, -0.01])), [-1.0])
    env = mc.MountainCar()
    assert env.horizon == 999 and env.episode_metrics.success == "goal"
    state = env.reset(jax.random.PRNGKey(0))
    state = state.replace(obs=jnp.asarray([-0.5, 0.02]))
    demo = mc.noisy_rule(noise=0.5, jitter=0.1)
    actions, log_q = jax.vmap(lambda k: demo.act(state, k))(jax.random.split(jax.random.PRNGKey(1), 4000))
    a = np.asarray(actions)[:, 0]
    near = np.abs(a - 1.0) < 0.4
    assert abs(near.mean() - (0.5 + 0.5 * 0.2)) < 0.04  # half the rule's jittered push, plus uniform mass near 1
    want = np.log(0.5 * np.exp(-0.5 * ((a - 1.0) / 0.1) ** 2) / (0.1 * np.sqrt(2 * np.pi)) + 0.5 * 0.5 * (np.abs(a) <= 1))
    np.testing.assert_allclose(np.asarray(log_q), want, rtol=1e-4)


def test_mountaincar_example_runs_at_smoke_size(tmp_path):
    mc = _load("mountaincar_temporal")
    assert mc.main(["--smoke", "--seeds", "2", "--out", str(tmp_path / "runs"), "--results", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "mountaincar-temporal-smoke.json").read_text())
    assert set(summary["rows"]) == {"TP V1", "TP V1 anneal", "TP V1 appendix", "PPO"}
    for row in summary["rows"].values():
        assert np.isfinite(row["policy_return"]) and row["policy_return_se"] >= 0
        assert 0.0 <= row["policy_goal_rate"] <= 1.0 and len(row["policy_return_per_seed"]) == 2
    assert np.isfinite(summary["demonstrator_return"]) and summary["demonstrator_return_se"] > 0
    assert 0.0 <= summary["demonstrator_goal_rate"] <= 1.0
    m = read_metrics(tmp_path / "runs" / "tp-v1" / "metrics.csv")
    assert np.all(np.isfinite(m["beta"])) and np.all(np.isfinite(m["imitation_loss"]))
    assert mc.main(["--seeds", "0"]) == 2


def test_the_env_from_scratch_trains_with_tp_through_its_yaml(tmp_path, monkeypatch):
    """examples/cart_stop.yaml names its env as a file (`examples/cart_stop.py:make_env`), from the repository
    root; the PD controller shares control and its label is the imitation target."""
    monkeypatch.chdir(ROOT)
    out = tmp_path / "cart"
    code = jaxphase_main(["train", "examples/cart_stop.yaml", "--out", str(out), "--quiet",
                          "--set", "ppo.total_steps=512", "--set", "ppo.num_envs=4", "--set", "ppo.num_minibatches=2",
                          "--set", "ppo.update_epochs=1", "--set", "network.hidden=[16, 16]", "--set", "run.seeds=1",
                          "--set", "run.chunk_iterations=2", "--set", "run.eval_episodes=1",
                          "--set", "temporal.window=2", "--set", "temporal.threshold=-1"])
    assert code == 0
    m = read_metrics(out / "metrics.csv")
    assert m["beta"][-1] > 0.0  # threshold -1: every window passes, beta rises
    assert np.all(np.isfinite(m["rule_distance"]))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["demonstrator_score"] is not None


def test_the_cart_controller_is_what_the_docstring_says():
    cart = _load("cart_stop")
    env = cart.make_env()
    s = env.reset(jax.random.PRNGKey(0)).replace(pipeline_state=jnp.asarray([0.0, 0.2, 0.5]))
    np.testing.assert_allclose(env.controller(s), [np.clip(1.0 * 0.5 - 0.5 * 0.2, -1, 1)], rtol=1e-6)
    nxt = env.step(s, jnp.asarray([1.0]))
    np.testing.assert_allclose(nxt.pipeline_state[:2], [0.0 + 0.1 * 0.3, 0.3], rtol=1e-6)
    with pytest.raises(ValueError):
        cart.CartStop.episode_metrics.__class__(headline="nope")
