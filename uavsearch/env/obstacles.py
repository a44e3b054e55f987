"""Random obstacle layouts, re-drawn each reset (S3); a fixed layout is the world's own (env/world.py)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.env.geometry import inside_rects

PARKED = (-1e4, -1e4, -1e4 + 1.0, -1e4 + 1.0)  # an unused obstacle slot: far outside any area, seen by nothing


def _fits(rect: jax.Array, placed: jax.Array, n_placed: jax.Array, params) -> jax.Array:
    """Whether `rect` keeps the gap to the first n_placed rectangles and the start clearance."""
    gap = params.layout_min_gap
    apart = (
        (rect[2] + gap <= placed[:, 0])
        | (placed[:, 2] + gap <= rect[0])
        | (rect[3] + gap <= placed[:, 1])
        | (placed[:, 3] + gap <= rect[1])
    )
    apart = apart | (jnp.arange(placed.shape[0]) >= n_placed)
    starts = jnp.asarray(params.starts, dtype=jnp.float32)
    clear = ~jnp.any(inside_rects(starts, rect[None], params.layout_start_clearance))
    return jnp.all(apart) & clear


def sample_rects(key: jax.Array, params) -> jax.Array:
    """Draw the world's `layout_count` non-overlapping rectangles with sides in [side_min, side_max]
    into the M slots ([M, 4]; the slots after them parked)."""
    from uavsearch.env.world import as_env  # world.py imports this module

    params = as_env(params)

    def draw(k):
        k_size, k_pos = jax.random.split(k)
        side = jax.random.uniform(k_size, (2,), minval=params.layout_side_min, maxval=params.layout_side_max)
        lo = jax.random.uniform(k_pos, (2,), minval=0.0, maxval=params.size - side)
        return jnp.concatenate([lo, lo + side])

    def place(i, carry):
        k, placed = carry

        def body(c):
            kk, _ = c
            kk, k_draw = jax.random.split(kk)
            return kk, draw(k_draw)

        used = i < params.layout_count

        def cond(c):
            return used & ~_fits(c[1], placed, i, params)

        k, k0 = jax.random.split(k)
        k, rect = jax.lax.while_loop(cond, body, (k, draw(k0)))
        return k, placed.at[i].set(jnp.where(used, rect, jnp.asarray(PARKED, rect.dtype)))

    m = params.n_obstacles
    placed = jnp.zeros((m, 4))
    _, placed = jax.lax.fori_loop(0, m, place, (key, placed))
    return placed
