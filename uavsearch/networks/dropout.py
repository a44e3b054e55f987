"""Dropout with a counter-based hash mask: the same contract as flax's, a fraction of XLA:CPU's cost.

jax.random.bernoulli on CPU runs threefry as rolled loops; for the critic's [2, B, 512] features that
was a third of an NGASAC update. Here one threefry draw seeds a murmur3 finaliser applied to each
element's index (a few integer ops that fuse into one loop). Good enough statistics for dropout.
"""

from __future__ import annotations

import math

import flax.linen as nn
import jax
import jax.numpy as jnp


def hash_uniform_bits(key: jax.Array, shape: tuple[int, ...], features_first: bool = False) -> jax.Array:
    """uint32 pseudo-random bits of `shape` from one key: fmix32(index * golden + seed).

    With `features_first` the array is [D, *batch] and each element gets the bits it would get in
    the same array laid out [*batch, D], so the layout does not change the draws.
    """
    seed = jax.random.bits(key, (), jnp.uint32)
    if features_first:
        x = jnp.moveaxis(jax.lax.iota(jnp.uint32, math.prod(shape)).reshape(shape[1:] + shape[:1]), -1, 0)
    else:
        x = jax.lax.iota(jnp.uint32, math.prod(shape)).reshape(shape)
    x = x * jnp.uint32(0x9E3779B9) + seed
    x = (x ^ (x >> 16)) * jnp.uint32(0x85EBCA6B)
    x = (x ^ (x >> 13)) * jnp.uint32(0xC2B2AE35)
    return x ^ (x >> 16)


class HashDropout(nn.Module):
    """Zero each element with probability `rate` and scale the rest by 1 / (1 - rate)."""

    rate: float
    features_first: bool = False  # x is [D, *batch]: the mask the [*batch, D] layout would get

    @nn.compact
    def __call__(self, x: jax.Array, deterministic: bool) -> jax.Array:
        """x -> x in deterministic mode, else the dropped and rescaled x (needs the 'dropout' rng)."""
        if deterministic or self.rate == 0.0:
            return x
        threshold = jnp.uint32(min(int(self.rate * 2**32), 2**32 - 1))
        keep = hash_uniform_bits(self.make_rng("dropout"), x.shape, self.features_first) >= threshold
        return jnp.where(keep, x / (1.0 - self.rate), 0.0)
