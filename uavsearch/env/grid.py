"""The coverage grid as packed bits: one uint32 word holds 32 cells of a row.

Shape legend: G grid rows (= columns), W uint32 words per row, B visit-count bit planes.
A grid is stored word-major, [W, G]: word w of every row side by side, so that the rows (100 of
them, not the 4 words) are the minor axis XLA:CPU vectorises over (faster vmapped steps than
[G, W]; benchmarks/env_throughput.py).
A disc or rectangle covers a contiguous run of cells in each row, so its mask is built from two
column indices per row with shifts, and areas are popcounts. This keeps a step's coverage work
at O(G * W) word operations instead of O(G^2) cell tests (hand-written because no library does
this; it is what makes the vmapped simulator fast). A cell belongs to a shape when its centre
does.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

FULL = jnp.uint32(0xFFFFFFFF)


def words_per_row(n_cells: int) -> int:
    """W, the uint32 words that hold one row of n_cells cells."""
    return (n_cells + 31) // 32


def runs_to_bits(lo: jax.Array, hi: jax.Array, n_words: int) -> jax.Array:
    """Mask of the cells lo..hi (inclusive) of each row; empty where hi < lo.

    Relies on XLA's shift semantics: a shift by >= 32 bits gives 0, so FULL << 32 == 0.

    Args:
      lo, hi: [..., G] int32 first and last covered column of each row.
    Returns:
      [..., W, G] uint32.
    """
    base = (32 * jnp.arange(n_words, dtype=jnp.int32))[:, None]
    a = jnp.clip(lo[..., None, :] - base, 0, 32)
    b = jnp.maximum(jnp.clip(hi[..., None, :] + 1 - base, 0, 32), a)
    return jnp.left_shift(FULL, a.astype(jnp.uint32)) ^ jnp.left_shift(FULL, b.astype(jnp.uint32))


def disc_runs(centre: jax.Array, radius: jax.Array, n_cells: int, cell: float) -> tuple[jax.Array, jax.Array]:
    """(lo, hi) [G] first and last column of each row whose cell centres lie in the disc."""
    yc = (jnp.arange(n_cells, dtype=jnp.float32) + 0.5) * cell
    h2 = radius**2 - (yc - centre[1]) ** 2
    h = jnp.sqrt(jnp.maximum(h2, 0.0))
    lo = jnp.ceil((centre[0] - h) / cell - 0.5).astype(jnp.int32)
    hi = jnp.floor((centre[0] + h) / cell - 0.5).astype(jnp.int32)
    return jnp.maximum(lo, 0), jnp.where(h2 >= 0, jnp.minimum(hi, n_cells - 1), -1)


def disc_bits(centre: jax.Array, radius: jax.Array, n_cells: int, cell: float) -> jax.Array:
    """Cells whose centres lie within `radius` of `centre` ([2]); returns [W, G]."""
    return runs_to_bits(*disc_runs(centre, radius, n_cells, cell), words_per_row(n_cells))


def discs_union(centres: jax.Array, radius: jax.Array, n_cells: int, cell: float) -> jax.Array:
    """Cells inside any of K discs of one radius ([K, 2] centres); returns [W, G].

    All discs' row runs first ([K, G]), then all word masks at once ([K, W, G]) and one
    reduction, which XLA:CPU runs faster than a vmap of `disc_bits`. Keep the reduction: an
    explicit chain of ORs, like any elementwise rewrite of the searchers' distance check in
    `core._failures`, lets XLA fuse work into every grid word and makes steps several times slower
    (benchmarks/env_throughput.py).
    """
    lo, hi = jax.vmap(lambda c: disc_runs(c, radius, n_cells, cell))(centres)
    return union(runs_to_bits(lo, hi, words_per_row(n_cells)))


def rect_bits(rect: jax.Array, n_cells: int, cell: float) -> jax.Array:
    """Cells whose centres lie in the closed rectangle (xmin, ymin, xmax, ymax); [W, G]."""
    yc = (jnp.arange(n_cells, dtype=jnp.float32) + 0.5) * cell
    inside = (yc >= rect[1]) & (yc <= rect[3])
    lo = jnp.maximum(jnp.ceil(rect[0] / cell - 0.5).astype(jnp.int32), 0)
    hi = jnp.minimum(jnp.floor(rect[2] / cell - 0.5).astype(jnp.int32), n_cells - 1)
    return runs_to_bits(jnp.full((n_cells,), lo), jnp.where(inside, hi, -1), words_per_row(n_cells))


def union(masks: jax.Array) -> jax.Array:
    """Bitwise OR over the leading axis: [K, W, G] -> [W, G]."""
    return jax.lax.reduce(masks, jnp.uint32(0), jax.lax.bitwise_or, (0,))


def count(bits: jax.Array) -> jax.Array:
    """Number of set cells in a [..., W, G] mask, as int32 over the last two axes.

    The W words of a row are added explicitly before the sum over rows: a two-axis reduction
    of the popcounts is XLA:CPU's slowest way to count them.
    """
    per_word = jax.lax.population_count(bits)
    per_row = per_word[..., 0, :]
    for w in range(1, bits.shape[-2]):
        per_row = per_row + per_word[..., w, :]
    return jnp.sum(per_row, axis=-1).astype(jnp.int32)


def free_bits(obstacles: jax.Array, n_cells: int, cell: float) -> jax.Array:
    """Cells not inside any obstacle ([M, 4] rectangles); [W, G], padding bits cleared."""
    n_words = words_per_row(n_cells)
    full_rows = runs_to_bits(jnp.zeros((n_cells,), jnp.int32), jnp.full((n_cells,), n_cells - 1), n_words)
    if obstacles.shape[0] == 0:
        return full_rows
    blocked = union(jax.vmap(lambda r: rect_bits(r, n_cells, cell))(obstacles))
    return full_rows & ~blocked


def add_visits(planes: tuple[jax.Array, ...], mask: jax.Array) -> tuple[jax.Array, ...]:
    """Add one visit to the cells of `mask` in bit-sliced saturating counters (B planes [W, G]).

    The planes are separate arrays, not one stacked [B, W, G]: stacking inside `vmap` gave XLA a
    transposed layout and an extra copy that cost a third of a step.
    """
    carry = mask
    out = []
    for plane in planes:
        out.append(plane ^ carry)
        carry = plane & carry
    return tuple(p | carry for p in out)  # cells that overflowed stay at the maximum (all ones)


def unpack(bits: jax.Array, n_cells: int) -> jax.Array:
    """[..., W, G] uint32 -> [..., G, G] bool (row = y index, column = x index)."""
    shifts = jnp.arange(32, dtype=jnp.uint32)
    rows = jnp.swapaxes(bits, -1, -2)  # [..., G, W]
    cells = (rows[..., None] >> shifts) & jnp.uint32(1)
    return cells.reshape(*rows.shape[:-1], -1)[..., :n_cells].astype(bool)


def visit_counts(planes: tuple[jax.Array, ...], n_cells: int) -> jax.Array:
    """Decode bit-sliced counters (B planes [W, G]) into int32 counts [G, G]."""
    return sum((2**b) * unpack(p, n_cells).astype(jnp.int32) for b, p in enumerate(planes))
