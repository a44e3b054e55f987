"""The evader (§5.2): random or evasive motion at constant speed with obstacle and boundary avoidance.

Shape legend: N searchers, M obstacles, C candidate headings.
Invariants (tested): the evader never enters an obstacle and never leaves the area. It moves
`evader_speed * dt` every step but one whose 16 fallback headings are all blocked: then it stays
put for that step. Avoidance comes before the turn limit, so a fallback heading may turn further.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch import rng
from uavsearch.env.world import as_env
from uavsearch.env.geometry import inside_area, inside_rects, length2, rect_offsets, rotated, wrap_angle

N_CANDIDATES = 16  # fallback headings, pi/8 apart, tried nearest to the desired one first
AVOID_GAIN = 3.0  # weight of the repulsion against the desired direction (choice)
SAFETY_MARGIN = 0.5  # m kept from obstacle faces by the fallback


def spawn_ok(p: jax.Array, obstacles: jax.Array, params) -> jax.Array:
    """Whether a spawn point is valid: margin from obstacles and boundary, unseen at t = 0."""
    m = params.evader_spawn_margin
    in_area = jnp.all((p >= m) & (p <= params.size - m))
    starts = jnp.asarray(params.starts, dtype=jnp.float32)
    unseen = jnp.all(length2(starts - p) > params.sensing_radius**2)
    if obstacles.shape[0] == 0:
        return in_area & unseen
    dx, dy = rect_offsets(p, obstacles)  # squared distances: no sqrt in the hot reset path
    clear = jnp.all(dx * dx + dy * dy >= m**2)
    return in_area & unseen & clear


def spawn(key: jax.Array, obstacles: jax.Array, params, batch: int = 8) -> tuple[jax.Array, jax.Array]:
    """Uniform rejection sampling of every target's spawn point, and uniform headings.

    One random draw gives each target `batch` candidates (the first valid one is kept) and its
    heading, so that under `vmap` the retry loop almost never runs: random draws are a large
    share of an auto-reset's cost on the CPU.

    Returns:
      (positions [T, 2], headings [T]).
    """
    n = params.n_targets

    def draw(k):
        u = rng.uniform(k, (n, 2 * batch + 1))
        pts = u[:, : 2 * batch].reshape(n, batch, 2) * params.size
        ok = jax.vmap(jax.vmap(lambda q: spawn_ok(q, obstacles, params)))(pts)  # [T, batch]
        first = jnp.argmax(ok, axis=-1)
        return pts[jnp.arange(n), first], jnp.any(ok, axis=-1), (2 * u[:, -1] - 1) * jnp.pi

    pos, ok, heading = draw(key)

    def retry(carry):
        round_, pos, ok = carry
        new_pos, new_ok, _ = draw(jax.random.fold_in(key, round_))
        return round_ + 1, jnp.where(ok[:, None], pos, new_pos), ok | new_ok

    _, pos, _ = jax.lax.while_loop(lambda c: ~jnp.all(c[2]), retry, (jnp.int32(1), pos, ok))
    return pos, heading


def _repulsion(p: jax.Array, obstacles: jax.Array, params) -> jax.Array:
    """Sum of unit pushes away from obstacles and walls closer than the avoid distance ([2])."""
    reach = params.evader_avoid_distance
    rep = jnp.zeros(2)
    if obstacles.shape[0] > 0:
        dx, dy = rect_offsets(p, obstacles)  # [M] each
        d = jnp.sqrt(dx * dx + dy * dy)
        w = jnp.clip((reach - d) / reach, 0.0, 1.0) / jnp.maximum(d, 1e-6)
        rep = rep + jnp.stack([jnp.sum(dx * w), jnp.sum(dy * w)])
    walls = jnp.stack([p[0], params.size - p[0], p[1], params.size - p[1]])  # west, east, south, north
    w = jnp.clip((reach - walls) / reach, 0.0, 1.0)  # pushes along +x, -x, +y, -y
    return rep + jnp.stack([w[0] - w[1], w[2] - w[3]])


def desired_heading(key, p, heading, searchers, seen, obstacles, params) -> jax.Array:
    """The heading the evader wants before the turn limit: wander, flee, then avoid."""
    params = as_env(params)
    wander = heading + rng.uniform(key, (), -params.evader_random_turn, params.evader_random_turn)
    gaps = p - searchers  # [N, 2]
    nearest = jnp.argmin(length2(gaps))
    flee = jnp.arctan2(gaps[nearest, 1], gaps[nearest, 0])
    want = jnp.where(params.evasive & seen, flee, wander)  # the random evader only wanders
    rep = _repulsion(p, obstacles, params)
    vec = jnp.stack([jnp.cos(want), jnp.sin(want)]) + AVOID_GAIN * rep
    return jnp.where(jnp.any(rep != 0.0), jnp.arctan2(vec[1], vec[0]), want)


def move_evader(key, p, heading, searchers, seen, obstacles, params):
    """One evader step; the turn is limited, and a blocked step falls back to the nearest free heading.

    Args:
      p: [2] position; heading: [] rad; searchers: [N, 2]; seen: [] bool (at the step's start).
    Returns:
      (position [2], heading []).
    """
    want = desired_heading(key, p, heading, searchers, seen, obstacles, params)
    limit = params.evader_turn_max * params.dt
    turned = heading + jnp.clip(wrap_angle(want - heading), -limit, limit)
    k = jnp.arange(N_CANDIDATES)
    offsets = jnp.where(k % 2 == 1, 1.0, -1.0) * ((k + 1) // 2) * (2 * jnp.pi / N_CANDIDATES)
    cand = turned + offsets  # [C], offsets 0, +d, -d, +2d, ...
    new = p + params.evader_speed * params.dt * rotated(turned, offsets)  # [C, 2]
    ok = inside_area(new, params.size)
    if obstacles.shape[0] > 0:
        ok = ok & ~jnp.any(inside_rects(new, obstacles, SAFETY_MARGIN), axis=-1)
    first = jnp.argmax(ok)
    any_ok = jnp.any(ok)
    return jnp.where(any_ok, new[first], p), wrap_angle(jnp.where(any_ok, cand[first], heading))
