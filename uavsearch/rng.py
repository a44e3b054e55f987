"""The package's own random draws: `split`, `uniform`, `normal` and `randint` with an unrolled Threefry-2x32 hash.

jax.random lowers Threefry on the CPU as a rolled loop (five iterations of four rounds), which
XLA cannot fuse with the arithmetic around it; a vmapped step then spends a large share of its
time in those loops. The same hash written out round by round (ten lines, hand-written for that
reason) fuses, which makes vmapped steps faster (benchmarks/env_throughput.py). The environment,
the actors' noise, the off-policy loop and the replay's batch indices draw with it.

These functions return exactly the bits jax.random returns for the default key implementation
with `jax_threefry_partitionable` on (tested bitwise), so a seed gives the same episodes either
way. Any other key implementation or setting falls back to jax.random itself.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

_ROTATIONS = ((13, 15, 26, 6), (17, 29, 16, 24))
_PARITY = np.uint32(0x1BD11BDA)
_ONE_BITS = np.uint32(np.array(1.0, np.float32).view(np.uint32))


def threefry2x32(k1, k2, x1, x2):
    """Threefry-2x32 with 20 rounds (Salmon et al. 2011), elementwise over uint32 arrays."""
    ks = (k1, k2, k1 ^ k2 ^ _PARITY)
    x1, x2 = x1 + ks[0], x2 + ks[1]
    for i in range(5):
        for r in _ROTATIONS[i % 2]:
            x1 = x1 + x2
            x2 = ((x2 << np.uint32(r)) | (x2 >> np.uint32(32 - r))) ^ x1
        x1 = x1 + ks[(i + 1) % 3]
        x2 = x2 + ks[(i + 2) % 3] + np.uint32(i + 1)
    return x1, x2


def _words(key: jax.Array):
    """(k1, k2, wrap) of one raw uint32[2] or typed threefry key; None where jax.random must draw."""
    if not jax.config.jax_threefry_partitionable:
        return None
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        if key.ndim != 0 or str(jax.random.key_impl(key)) != "threefry2x32":
            return None
        data = jax.random.key_data(key)
        return data[0], data[1], lambda d: jax.random.wrap_key_data(d, impl="threefry2x32")
    if key.dtype != jnp.uint32 or key.shape != (2,):
        return None
    return key[0], key[1], lambda d: d


def _hash(k1, k2, shape: tuple[int, ...]):
    """The two hash words for counters 0..prod(shape)-1 laid out in `shape` (as jax.random)."""
    count = jnp.arange(int(np.prod(shape)), dtype=jnp.uint32).reshape(shape)
    return threefry2x32(k1, k2, jnp.zeros_like(count), count)


def split(key: jax.Array, num: int = 2) -> jax.Array:
    """Same as `jax.random.split(key, num)` for one key."""
    words = _words(key)
    if words is None:
        return jax.random.split(key, num)
    k1, k2, wrap = words
    b1, b2 = _hash(k1, k2, (num,))
    return wrap(jnp.stack([b1, b2], axis=-1))


def uniform(key: jax.Array, shape: tuple[int, ...] = (), minval=0.0, maxval=1.0) -> jax.Array:
    """Same as `jax.random.uniform(key, shape, jnp.float32, minval, maxval)` for one key."""
    if _words(key) is None:
        return jax.random.uniform(key, shape, jnp.float32, minval, maxval)
    floats = jax.lax.bitcast_convert_type(_bits(key, tuple(shape)) >> np.uint32(9) | _ONE_BITS, jnp.float32) - 1.0
    lo, hi = jnp.float32(minval), jnp.float32(maxval)
    return jnp.maximum(lo, floats * (hi - lo) + lo)


def normal(key: jax.Array, shape: tuple[int, ...] = ()) -> jax.Array:
    """Same as `jax.random.normal(key, shape, jnp.float32)` for one key: sqrt(2) erfinv(u), u ~ U(-1, 1)."""
    if _words(key) is None:
        return jax.random.normal(key, shape, jnp.float32)
    lo = np.nextafter(np.float32(-1.0), np.float32(0.0))
    return np.float32(np.sqrt(2.0)) * jax.lax.erf_inv(uniform(key, shape, lo, 1.0))


def randint(key: jax.Array, shape: tuple[int, ...], minval, maxval) -> jax.Array:
    """Same as `jax.random.randint(key, shape, minval, maxval)` (int32) for one key and int32 bounds.

    jax.random's method: two 32-bit words per value, reduced modulo the span as a 64-bit number
    would be (maxval <= minval gives minval).
    """
    if _words(key) is None:
        return jax.random.randint(key, shape, minval, maxval)
    k_high, k_low = split(key)
    high, low = (_bits(k, tuple(shape)) for k in (k_high, k_low))
    minval, maxval = jnp.asarray(minval, jnp.int32), jnp.asarray(maxval, jnp.int32)
    span = jnp.where(maxval <= minval, jnp.uint32(1), (maxval - minval).astype(jnp.uint32))
    multiplier = (jnp.uint32(2**16) % span) ** 2 % span  # 2**32 mod span, without overflow
    offset = ((high % span) * multiplier + low % span) % span
    return minval + offset.astype(jnp.int32)


def _bits(key: jax.Array, shape: tuple[int, ...]) -> jax.Array:
    """uint32 bits of `shape` from one key whose words are known (jax.random.bits)."""
    k1, k2, _ = _words(key)
    b1, b2 = _hash(k1, k2, shape)
    return b1 ^ b2
