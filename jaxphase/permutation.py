"""`jax.random.permutation(key, n)`, bit for bit, in a fraction of its time on XLA:CPU.

JAX shuffles by sorting: a few rounds of `lax.sort_key_val` of fresh random 32-bit keys, stably. On XLA:CPU a
sort with a payload calls a compiled comparator per comparison, while a sort of one primitive array takes a
fast path (`jaxphase bench ppo --profile` sets the whole iteration with these shuffles against it with JAX's:
1.14-1.16x in docs/benchmarks.md). So each round here is a
least-significant-digit radix sort built from single-array sorts: each pass packs a digit of the keys and the
element's current rank into one uint32 and sorts that. A stable sort by each digit in turn, lowest first, is a
stable sort by the whole key, so the permutation is exactly JAX's (tests/test_permutation.py checks it against
`jax.random.permutation` over sizes and keys). PPO draws its minibatch shuffles with it.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

MAX_INDEX_BITS = 20  # beyond 2^20 elements the passes multiply; JAX's own permutation is used there


def _rounds(n: int) -> int:
    """The sort rounds `jax.random.permutation` runs for n elements (its fixed rule)."""
    return int(np.ceil(3 * np.log(max(1, n)) / np.log(np.iinfo(np.uint32).max)))


def stable_argsort_u32(keys: jax.Array) -> jax.Array:
    """The order that stably sorts the (n,) uint32 `keys` (ties by position), as lax.sort_key_val does."""
    n = keys.shape[-1]
    index_bits = max(1, math.ceil(math.log2(n)))
    digit_bits = 32 - index_bits
    position = jnp.arange(n, dtype=jnp.uint32)
    order = position
    shift = 0
    while shift < 32:
        width = min(digit_bits, 32 - shift)
        digit = (keys[order] >> shift) & jnp.uint32((1 << width) - 1)
        ranks = jax.lax.sort((digit << index_bits) | position) & jnp.uint32((1 << index_bits) - 1)
        order = order[ranks]
        shift += width
    return order.astype(jnp.int32)


def permutation(key: jax.Array, n: int) -> jax.Array:
    """(n,) int32: exactly `jax.random.permutation(key, n)`."""
    if n > 1 << MAX_INDEX_BITS:
        return jax.random.permutation(key, n)
    x = jnp.arange(n, dtype=jnp.int32)
    for _ in range(_rounds(n)):
        key, subkey = jax.random.split(key)
        x = x[stable_argsort_u32(jax.random.bits(subkey, (n,), jnp.uint32))]
    return x
