"""float64 inside a float32 program (`envs.fetch.local_x64.float64_call`): what the MJX backend's float64
physics relies on, on functions small enough to compile in a second."""

import jax
import jax.numpy as jnp
import numpy as np

from envs.fetch.local_x64 import float64_call

# offsets below float32's resolution at 1.0: rounded to float32 they tie and argmin / argmax pick index 0
OFFSETS = np.array([2.0, 1.0, 3.0, 2.0], np.float32)


def _one(x, scale):
    """float32 in; float64 inside (1 + x * 1e-12 and its argmin / argmax, a literal times a float64); float32 out."""
    with jax.enable_x64(True):
        wide = 1.0 + x.astype(jnp.float64) * 1e-12
        picks = jnp.stack([jnp.argmin(wide), jnp.argmax(wide)]).astype(jnp.int32)
        return {"picks": picks, "tiny": ((wide - 1.0) * scale.astype(jnp.float64)).astype(jnp.float32)}


calls = {"many": 0}


def _many(x, scale):
    calls["many"] += 1
    return jax.vmap(_one)(x, scale)


f = float64_call(_one, _many)


def test_float64_inside_float32_outside():
    assert not jax.config.jax_enable_x64
    out = jax.jit(f)(jnp.asarray(OFFSETS), jnp.float32(2.0))
    assert out["picks"].tolist() == [1, 2]  # float64 resolved the offsets (float32 would give [0, 0])
    assert out["tiny"].dtype == jnp.float32 and out["picks"].dtype == jnp.int32
    np.testing.assert_allclose(np.asarray(out["tiny"]), 2e-12 * OFFSETS, rtol=1e-6)


def test_batched_by_its_own_rule_under_nested_vmap_scan_and_jit():
    """The trainer's pattern (vmap over seeds of a scan over steps of a vmap over envs): the outer
    transformations re-batch the scan body, which broke a plain local `enable_x64`."""
    xs = jnp.asarray(np.stack([np.roll(OFFSETS, k) for k in range(6)]).reshape(2, 3, 4))
    scales = jnp.arange(1.0, 7.0, dtype=jnp.float32).reshape(2, 3)

    def rollout(x, scale):  # one seed: 2 scan steps over 3 envs
        def body(carry, _):
            out = jax.vmap(f)(x, scale + carry)
            return carry + 1.0, out
        return jax.lax.scan(body, jnp.float32(0.0), None, length=2)[1]

    before = calls["many"]
    out = jax.jit(jax.vmap(rollout))(xs, scales)
    assert calls["many"] > before  # the batch ran as `many`, not as a vmap of `one`'s operations
    for s in range(2):
        for t in range(2):
            for e in range(3):
                one = f(xs[s, e], scales[s, e] + t)
                assert out["picks"][s, t, e].tolist() == one["picks"].tolist()
                np.testing.assert_array_equal(np.asarray(out["tiny"][s, t, e]), np.asarray(one["tiny"]))
    assert out["picks"][0, 0, 0].tolist() == [1, 2]


def test_unbatched_and_moved_arguments_are_batched_like_vmap():
    """`in_axes` other than 0 and None (the rule's moveaxis and broadcast paths), nested with mixed axes."""
    xs = jnp.asarray(np.stack([np.roll(OFFSETS, k) for k in range(3)]))  # (3, 4)
    scale = jnp.float32(3.0)
    out = jax.jit(jax.vmap(f, in_axes=(1, None)))(xs.T, scale)  # batch on axis 1 of x, scale broadcast
    for e in range(3):
        assert out["picks"][e].tolist() == f(xs[e], scale)["picks"].tolist()
    scales = jnp.asarray([1.0, 2.0], jnp.float32)
    grid = jax.jit(jax.vmap(jax.vmap(f, in_axes=(0, None)), in_axes=(None, 0)))(xs, scales)  # (2, 3)
    for s_ in range(2):
        for e in range(3):
            np.testing.assert_array_equal(np.asarray(grid["tiny"][s_, e]), np.asarray(f(xs[e], scales[s_])["tiny"]))
    with jax.disable_jit():  # eager calls go through one cached jit, also under disable_jit
        assert f(xs[0], scale)["picks"].tolist() == [1, 2]
