"""Brax's own trainers run on every env of this project, called as Brax's docs show (no shim call of ours:
importing an env module installs it), and what they return is usable: finite parameters, a policy in range."""

from __future__ import annotations

import functools

import envs  # noqa: F401  (first: it picks MuJoCo's headless GL before brax imports mujoco)
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.training.agents.ppo import networks as ppo_networks
from brax.training.agents.ppo import train as brax_ppo
from brax.training.agents.sac import networks as sac_networks
from brax.training.agents.sac import train as brax_sac

from envs.registration import make_jax_env

ENVS = {
    "pyflags": {"horizon": 32},
    "pyflags-reach": {"horizon": 32},
    "fetch-pick-and-place": {"horizon": 16},
    "fetch-slide": {"horizon": 16},
}


def _check_policy(env, make_policy, params, make_inference_kwargs=None):
    """The trained policy acts on a reset state with an action of the env's size, finite and in [-1, 1]."""
    policy = make_policy(params, deterministic=True)
    state = env.reset(jax.random.PRNGKey(0))
    action, _ = policy(state.obs[None], jax.random.PRNGKey(1))
    assert action.shape == (1, env.action_size)
    assert bool(jnp.all(jnp.isfinite(action))) and bool(jnp.all(jnp.abs(action) <= 1.0))


@pytest.mark.parametrize("name", list(ENVS))
def test_brax_ppo_trains_on_every_env(name):
    env = make_jax_env(name, **ENVS[name])
    horizon = ENVS[name]["horizon"]
    make = functools.partial(ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=(16,),
                             value_hidden_layer_sizes=(16,))
    progress = []
    make_policy, params, metrics = brax_ppo.train(
        environment=env, num_timesteps=2 * 8 * 8 * 4, episode_length=horizon, num_envs=8, unroll_length=8,
        batch_size=8, num_minibatches=2, num_updates_per_batch=1, num_evals=2, num_eval_envs=4,
        normalize_observations=True, network_factory=make, seed=0,
        progress_fn=lambda step, m: progress.append(step),
    )
    assert progress and progress[-1] > 0
    assert np.isfinite(float(metrics["eval/episode_reward"]))
    assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(params))
    _check_policy(env, make_policy, params)


@pytest.mark.parametrize("name", ["pyflags-reach", "fetch-pick-and-place"])
def test_brax_sac_trains_on_our_envs(name):
    env = make_jax_env(name, **ENVS[name])
    make = functools.partial(sac_networks.make_sac_networks, hidden_layer_sizes=(16,))
    make_policy, params, metrics = brax_sac.train(
        environment=env, num_timesteps=512, episode_length=ENVS[name]["horizon"], num_envs=4, batch_size=32,
        min_replay_size=64, max_replay_size=1024, grad_updates_per_step=1, num_evals=2, num_eval_envs=4,
        network_factory=make, seed=0,
    )
    assert np.isfinite(float(metrics["eval/episode_reward"]))
    assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(params))
    _check_policy(env, make_policy, params)


def test_importing_an_env_installs_the_brax_shim_and_the_reference_env_needs_no_jax():
    import subprocess
    import sys

    import envs.pyflags.env  # noqa: F401

    assert hasattr(jax, "device_put_replicated")
    probe = ("import sys, envs, envs.pyflags.reference, gymnasium as gym; gym.make('jaxphase/pyflags-reference-v0'); "
             "print('jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    x = jax.device_put_replicated({"a": jnp.arange(3.0)}, jax.local_devices())
    assert x["a"].shape == (len(jax.local_devices()), 3)
