"""jaxphase.permutation is jax.random.permutation bit for bit (PPO's minibatch shuffles rely on it: the
numbers of every run are unchanged by the faster shuffle)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxphase.permutation import permutation, stable_argsort_u32


@pytest.mark.parametrize("n", [1, 2, 3, 7, 64, 100, 512, 2048, 2049, 6000, 65536, 70000])
def test_equals_jax_random_permutation(n):
    keys = jax.random.split(jax.random.PRNGKey(n), 3)
    ours = jax.jit(jax.vmap(lambda k: permutation(k, n)))(keys)
    theirs = jax.vmap(lambda k: jax.random.permutation(k, n))(keys)
    np.testing.assert_array_equal(np.asarray(ours), np.asarray(theirs))
    assert ours.dtype == theirs.dtype


def test_ties_keep_their_order_as_a_stable_sort_does():
    keys = jnp.asarray(np.random.default_rng(0).integers(0, 4, 3000), jnp.uint32) << 30  # many ties, high bits
    want = jax.lax.sort_key_val(keys, jnp.arange(3000))[1]
    np.testing.assert_array_equal(np.asarray(stable_argsort_u32(keys)), np.asarray(want))
