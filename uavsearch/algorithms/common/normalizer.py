"""Running input normalisation (the role of the paper's batch normalisation, §4.3), switchable.

Statistics are per feature, pooled over agents, updated from every collected observation with
the parallel form of Welford's algorithm. The standard deviation is floored at 0.1 because the
inputs are already scaled to about [-1, 1]: a feature that was constant so far (the target block
before the first detection) must not explode when it first changes.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

STD_FLOOR, CLIP = 0.1, 5.0


class RunningNorm(NamedTuple):
    """Mean, variance and count of the features seen so far."""

    mean: jax.Array  # [O]
    var: jax.Array  # [O]
    count: jax.Array  # []

    @staticmethod
    def create(size: int) -> "RunningNorm":
        """Empty statistics (normalising with them is the identity)."""
        return RunningNorm(jnp.zeros(size), jnp.ones(size), jnp.zeros(()))

    def update(self, x: jax.Array) -> "RunningNorm":
        """Add a batch x [..., O] of samples."""
        x = x.reshape(-1, x.shape[-1])
        n = x.shape[0]
        b_mean, b_var = jnp.mean(x, 0), jnp.var(x, 0)
        total = self.count + n
        delta = b_mean - self.mean
        mean = self.mean + delta * n / total
        m2 = self.var * self.count + b_var * n + delta**2 * self.count * n / total
        return RunningNorm(mean, m2 / total, total)

    def __call__(self, x: jax.Array) -> jax.Array:
        """Normalise x [..., O] (identity before any update)."""
        std = jnp.maximum(jnp.sqrt(self.var), STD_FLOOR)
        return jnp.where(self.count > 0, jnp.clip((x - self.mean) / std, -CLIP, CLIP), x)


def standardize(norm: RunningNorm, x: jax.Array, floor: float = 1e-2) -> jax.Array:
    """(x - mean) / std without clipping (identity before any update): value targets in standard units."""
    std = jnp.maximum(jnp.sqrt(norm.var), floor)
    return jnp.where(norm.count > 0, (x - norm.mean) / std, x)


def unstandardize(norm: RunningNorm, y: jax.Array, floor: float = 1e-2) -> jax.Array:
    """The inverse of `standardize`: y std + mean."""
    std = jnp.maximum(jnp.sqrt(norm.var), floor)
    return jnp.where(norm.count > 0, y * std + norm.mean, y)
