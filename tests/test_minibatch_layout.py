"""`ppo.minibatch_layout`: the network's own Dense layer is flax's (the same parameters, the same outputs bit for
bit), its features-major path computes the same function, and an SGD on features-major minibatches trains the
same parameters as the default to float rounding."""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxphase.config import ConfigError, NetworkConfig, config_from_dict
from jaxphase.networks import ActorCritic, Dense
from jaxphase.normalization import RunningStats
from jaxphase.onpolicy.train import make_train


@pytest.mark.parametrize("shape", [(5, 7), (2, 3, 7)])
def test_dense_is_flax_dense_and_runs_features_major(shape):
    x = jax.random.normal(jax.random.PRNGKey(0), shape)
    init = nn.initializers.orthogonal(1.3)
    ours, flax_dense = Dense(4, kernel_init=init), nn.Dense(4, kernel_init=init)
    p_ours, p_flax = ours.init(jax.random.PRNGKey(1), x), flax_dense.init(jax.random.PRNGKey(1), x)
    assert jax.tree.structure(p_ours) == jax.tree.structure(p_flax)
    for a, b in zip(jax.tree.leaves(p_ours), jax.tree.leaves(p_flax)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ours.apply(p_ours, x), flax_dense.apply(p_flax, x))
    x_t = jnp.moveaxis(x, -1, 0)
    got = jnp.moveaxis(ours.apply(p_ours, x_t, True), 0, -1)
    np.testing.assert_allclose(got, flax_dense.apply(p_flax, x), rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("shared,intrinsic", [(False, False), (True, False), (False, True), (True, True)])
def test_actor_critic_features_major_is_the_same_function(shared, intrinsic):
    net = ActorCritic(NetworkConfig(hidden=(16, 8), shared=shared, activation="tanh"), 2, 1, intrinsic_value=intrinsic)
    params = net.init(jax.random.PRNGKey(0), jnp.zeros((11,)))
    obs = jax.random.normal(jax.random.PRNGKey(1), (9, 11))
    want = net.apply(params, obs)
    got = net.apply(params, obs.T, method=ActorCritic.features_major)
    for g, w in zip(got, want):
        assert g.shape == w.shape
        np.testing.assert_allclose(g, w, rtol=1e-5, atol=1e-6)


def test_features_major_normalisation_is_the_transpose():
    stats = RunningStats.create(6).update(jax.random.normal(jax.random.PRNGKey(2), (40, 6)) * 3.0 + 1.0)
    obs = jax.random.normal(jax.random.PRNGKey(3), (10, 6)) * 4.0
    np.testing.assert_array_equal(stats.normalize(obs.T, features_major=True), stats.normalize(obs).T)


TINY = {
    "env": {"name": "pyflags-reach", "horizon": 32},
    "network": {"hidden": [16, 16], "shared": False},
    "ppo": {"total_steps": 8 * 16 * 2, "num_envs": 8, "unroll_length": 16, "num_minibatches": 2, "update_epochs": 2},
    "run": {"chunk_iterations": 2},
}


def test_one_chunk_trains_the_same_parameters_in_either_layout():
    out = {}
    for layout in ("batch_major", "features_major"):
        trainer = make_train(config_from_dict({**TINY, "ppo": {**TINY["ppo"], "minibatch_layout": layout}}))
        state = trainer.init(jax.random.PRNGKey(0))
        perm = jnp.arange(trainer.config.ppo.batch_size)
        obs = jnp.zeros((trainer.config.ppo.batch_size, trainer.env.observation_size))
        mb = trainer.minibatches({"obs": obs}, perm)["obs"]
        out[layout] = (mb.shape, jax.jit(trainer.chunk)(state))
    size = out["batch_major"][0][-1]
    assert out["batch_major"][0] == (2, 64, size) and out["features_major"][0] == (2, size, 64)
    (bm, m_bm), (fm, m_fm) = out["batch_major"][1], out["features_major"][1]
    for a, b in zip(jax.tree.leaves(bm.params), jax.tree.leaves(fm.params)):
        np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(m_bm["loss"], m_fm["loss"], rtol=1e-3, atol=1e-6)
    np.testing.assert_array_equal(m_bm["episode_return"], m_fm["episode_return"])


def test_an_unknown_layout_names_the_field_and_the_choices():
    with pytest.raises(ConfigError, match=r"ppo\.minibatch_layout.*batch_major, features_major"):
        config_from_dict({**TINY, "ppo": {**TINY["ppo"], "minibatch_layout": "columns"}})
