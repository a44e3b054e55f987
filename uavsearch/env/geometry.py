"""Plane geometry on axis-aligned rectangles: inside tests, distances, ray casts (radar, eq. 15).

Shape legend: N searchers, M obstacles, R radar rays. Rectangles are [M, 4] (xmin, ymin, xmax, ymax).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

BIG = 1e9


def length(v: jax.Array) -> jax.Array:
    """Euclidean length over a trailing axis of 2, written per component.

    `jnp.linalg.norm(v, axis=-1)` lowers to a reduction over an axis of 2, which XLA:CPU runs
    as a separate, slow kernel; two multiplies and an add fuse with their neighbours.
    """
    return jnp.sqrt(length2(v))


def length2(v: jax.Array) -> jax.Array:
    """Squared Euclidean length over a trailing axis of 2."""
    return v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1]


def wrap_angle(a: jax.Array) -> jax.Array:
    """Map angles to [-pi, pi)."""
    return (a + jnp.pi) % (2 * jnp.pi) - jnp.pi


def inside_rects(p: jax.Array, rects: jax.Array, margin: float = 0.0) -> jax.Array:
    """[..., 2] points -> [..., M] whether each lies in each closed rectangle grown by margin."""
    x, y = p[..., None, 0], p[..., None, 1]
    return (
        (x >= rects[:, 0] - margin)
        & (x <= rects[:, 2] + margin)
        & (y >= rects[:, 1] - margin)
        & (y <= rects[:, 3] + margin)
    )


def inside_area(p: jax.Array, size: float) -> jax.Array:
    """[..., 2] points -> [...] whether each lies in the closed square [0, size]^2."""
    return (p[..., 0] >= 0.0) & (p[..., 0] <= size) & (p[..., 1] >= 0.0) & (p[..., 1] <= size)


def rect_offsets(p: jax.Array, rects: jax.Array) -> tuple[jax.Array, jax.Array]:
    """[..., 2] points -> ([..., M], [..., M]) x and y offsets from each rectangle's nearest point.

    Kept as two arrays rather than one [..., M, 2]: stacking and slicing the pair back costs
    more than the arithmetic itself on the CPU.
    """
    x, y = p[..., None, 0], p[..., None, 1]
    return x - jnp.clip(x, rects[:, 0], rects[:, 2]), y - jnp.clip(y, rects[:, 1], rects[:, 3])


def rect_distance(p: jax.Array, rects: jax.Array) -> jax.Array:
    """[..., 2] points -> [..., M] Euclidean distance to each rectangle (0 inside)."""
    dx, dy = rect_offsets(p, rects)
    return jnp.sqrt(dx * dx + dy * dy)


def rotated(heading: jax.Array, offsets: jax.Array) -> jax.Array:
    """[...] headings, [K] constant offsets -> [..., K, 2] unit vectors at heading + offset.

    Rotating (cos, sin) of the heading by constant angles costs one sin/cos per heading instead
    of one per ray; transcendental functions are the slow part of a step on the CPU.
    """
    c, s = jnp.cos(heading)[..., None], jnp.sin(heading)[..., None]
    co, so = jnp.cos(offsets), jnp.sin(offsets)
    return jnp.stack([c * co - s * so, s * co + c * so], axis=-1)


def ray_directions(heading: jax.Array, n_rays: int) -> jax.Array:
    """[...] headings -> [..., R, 2] unit vectors of rays evenly spaced from the heading."""
    return rotated(heading, 2 * jnp.pi * jnp.arange(n_rays) / n_rays)


def relative_sin_cos(vec: jax.Array, heading: jax.Array):
    """sin and cos of (bearing of vec) - heading without atan2: [..., 2], [...] -> ([...], [...])."""
    norm = jnp.maximum(length(vec), 1e-6)
    c, s = jnp.cos(heading), jnp.sin(heading)
    return (vec[..., 1] * c - vec[..., 0] * s) / norm, (vec[..., 0] * c + vec[..., 1] * s) / norm


def _select_min(a: jax.Array, b: jax.Array) -> jax.Array:
    """min(a, b) as one compare and select; for finite a, b it differs from jnp.minimum at most in
    the sign of a zero result (see `ray_cast`)."""
    return jnp.where(b < a, b, a)


def _select_max(a: jax.Array, b: jax.Array) -> jax.Array:
    """max(a, b) as one compare and select (b is the one taken on a tie: +0 for max(-0, 0.0))."""
    return jnp.where(a > b, a, b)


def _safe_inverse(d: jax.Array) -> jax.Array:
    """1/d, with |d| < 1e-9 treated as 1e-9 so that axis-parallel rays stay finite."""
    return 1.0 / jnp.where(jnp.abs(d) < 1e-9, 1e-9, d)


def ray_cast(
    origin: jax.Array,
    dirs: jax.Array,
    rects: jax.Array,
    max_range: float,
    size: float | None,
) -> jax.Array:
    """Length of each ray until it meets a rectangle or (if size is given) the area boundary.

    The slab test, written per axis (no trailing axis of 2) so that XLA vectorises it well, and
    one rectangle at a time with a running minimum: the [..., R, M] form with a min over M left
    XLA:CPU a separate reduction kernel. Inside that loop the minima and maxima are compares and
    selects, not jnp.minimum/maximum, whose NaN and signed-zero rules cost XLA:CPU several
    instructions each (`python benchmarks/env_throughput.py` shows both). For finite
    origins the result is bitwise the same (tested): the slab values are finite, a zero's sign
    never changes a comparison, and t_near's clamp at 0.0 returns +0 as jnp.maximum does. The
    boundary term keeps jnp's rules, so a NaN origin still gives NaN distances there.

    Args:
      origin: [..., 2] ray origins.
      dirs: [..., R, 2] unit directions.
      rects: [M, 4] obstacles.
      max_range: rays longer than this return max_range.
      size: side of the square area whose boundary the rays also see, or None.
    Returns:
      [..., R] distances in [0, max_range]; 0 when the origin is inside an obstacle.
    """
    ox, oy = origin[..., None, 0], origin[..., None, 1]  # [..., 1]
    ix, iy = _safe_inverse(dirs[..., 0]), _safe_inverse(dirs[..., 1])  # [..., R]
    hit = jnp.full(dirs.shape[:-1], max_range)
    for m in range(rects.shape[0]):  # M is static and small (<= a few dozen)
        xmin, ymin, xmax, ymax = rects[m, 0], rects[m, 1], rects[m, 2], rects[m, 3]
        tx1, tx2 = (xmin - ox) * ix, (xmax - ox) * ix  # [..., R]
        ty1, ty2 = (ymin - oy) * iy, (ymax - oy) * iy
        t_near = _select_max(_select_max(_select_min(tx1, tx2), _select_min(ty1, ty2)), 0.0)
        t_far = _select_min(_select_max(tx1, tx2), _select_max(ty1, ty2))
        hit = _select_min(hit, jnp.where(t_far >= t_near, t_near, BIG))
    if size is not None:
        wx = jnp.where(ix > 0, (size - ox) * ix, -ox * ix)  # rays nearly parallel give huge values
        wy = jnp.where(iy > 0, (size - oy) * iy, -oy * iy)
        hit = jnp.minimum(hit, jnp.maximum(jnp.minimum(wx, wy), 0.0))
    return hit


def radar(pos: jax.Array, heading: jax.Array, rects: jax.Array, params) -> jax.Array:
    """Radar returns lambda of every searcher: [N, 2], [N] -> [N, R] metres (eq. 15)."""
    dirs = ray_directions(heading, params.radar_rays)
    size = params.size if params.radar_sees_boundary else None
    return ray_cast(pos, dirs, rects, params.radar_range, size)
