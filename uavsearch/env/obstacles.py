"""Obstacle layouts: the fixed rectangles of a scenario, or random ones re-drawn each reset (S3)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.env.geometry import inside_rects


def _fits(rect: jax.Array, placed: jax.Array, n_placed: jax.Array, params) -> jax.Array:
    """Whether `rect` keeps the gap to the first n_placed rectangles and the start clearance."""
    spec = params.random_obstacles
    gap = spec.min_gap
    apart = (
        (rect[2] + gap <= placed[:, 0])
        | (placed[:, 2] + gap <= rect[0])
        | (rect[3] + gap <= placed[:, 1])
        | (placed[:, 3] + gap <= rect[1])
    )
    apart = apart | (jnp.arange(placed.shape[0]) >= n_placed)
    starts = jnp.asarray(params.starts, dtype=jnp.float32)
    clear = ~jnp.any(inside_rects(starts, rect[None], spec.start_clearance))
    return jnp.all(apart) & clear


def sample_rects(key: jax.Array, params) -> jax.Array:
    """Draw `count` non-overlapping rectangles with sides in [side_min, side_max] ([M, 4])."""
    spec = params.random_obstacles

    def draw(k):
        k_size, k_pos = jax.random.split(k)
        side = jax.random.uniform(k_size, (2,), minval=spec.side_min, maxval=spec.side_max)
        lo = jax.random.uniform(k_pos, (2,), minval=0.0, maxval=params.size - side)
        return jnp.concatenate([lo, lo + side])

    def place(i, carry):
        k, placed = carry

        def body(c):
            kk, _ = c
            kk, k_draw = jax.random.split(kk)
            return kk, draw(k_draw)

        def cond(c):
            return ~_fits(c[1], placed, i, params)

        k, k0 = jax.random.split(k)
        k, rect = jax.lax.while_loop(cond, body, (k, draw(k0)))
        return k, placed.at[i].set(rect)

    placed = jnp.zeros((spec.count, 4))
    _, placed = jax.lax.fori_loop(0, spec.count, place, (key, placed))
    return placed


def layout(key: jax.Array, params) -> jax.Array:
    """The obstacles of one episode ([M, 4])."""
    if params.random_obstacles is not None:
        return sample_rects(key, params)
    return jnp.asarray(params.obstacles, dtype=jnp.float32).reshape(-1, 4)
