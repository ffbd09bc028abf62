"""float64 inside a float32 program (`envs.fetch.local_x64`): what the MJX backend's float64 physics relies on."""

import jax
import jax.numpy as jnp
import numpy as np

from envs.fetch.local_x64 import allow_local_x64

# differ only below float32's resolution at 1.0: rounded to float32 they tie, and argmin / argmax pick index 0
VALUES = np.array([1.0 + 2e-12, 1.0 + 1e-12, 1.0 + 3e-12, 1.0 + 2e-12])


def test_argmin_argmax_of_float64_lower_inside_a_float32_program():
    allow_local_x64()
    assert not jax.config.jax_enable_x64

    @jax.jit
    def picks(offsets):  # float32 in and out; float64 only inside
        with jax.enable_x64(True):
            wide = 1.0 + offsets.astype(jnp.float64) * 1e-12
            grid = jnp.stack([wide, -wide])
            idx = (jnp.argmin(wide), jnp.argmax(wide), jnp.argmin(grid, axis=1), wide.argmax())
            return tuple(i.astype(jnp.int32) for i in idx), (wide - 1.0).astype(jnp.float32)

    (lo, hi, rows, method), small = picks(jnp.asarray((VALUES - 1.0) * 1e12, jnp.float32))
    assert (int(lo), int(hi), int(method)) == (VALUES.argmin(), VALUES.argmax(), VALUES.argmax()) == (1, 2, 2)
    assert rows.tolist() == [1, 2]
    assert small.dtype == jnp.float32
    np.testing.assert_allclose(np.asarray(small), VALUES - 1.0, rtol=1e-5)


def test_32_bit_argmin_argmax_are_unchanged():
    allow_local_x64()
    x = jnp.asarray(VALUES, jnp.float32)  # all 1.0 in float32: ties go to the first index, as JAX's own rule does
    assert x.dtype == jnp.float32
    got = jax.jit(lambda x: (jnp.argmin(x), jnp.argmax(x), jnp.argmin(jnp.array([3.0, -1.0, 2.0]))))(x)
    assert [int(g) for g in got] == [0, 0, 1] and got[0].dtype == jnp.int32
