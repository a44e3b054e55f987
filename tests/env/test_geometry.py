"""Radar distances against hand geometry: obstacle face, corner, boundary, nothing in range."""

import math

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.env.geometry import BIG, _safe_inverse, radar, ray_cast, ray_directions
from uavsearch.env.params import EnvParams

P = EnvParams()


def _radar(pos, heading, rects):
    return np.asarray(radar(jnp.array([pos]), jnp.array([heading]), jnp.array(rects, dtype=jnp.float32).reshape(-1, 4), P))[0]


def test_face_hit_and_free_rays():
    r = _radar([100.0, 500.0], 0.0, [[150.0, 470.0, 220.0, 530.0]])
    assert math.isclose(r[0], 50.0, abs_tol=1e-3)  # ray 0 along the heading meets the face x = 150
    assert math.isclose(r[4], 100.0, abs_tol=1e-3)  # north: nothing within 100 m
    assert math.isclose(r[1], 50.0 / math.cos(math.pi / 8), abs_tol=1e-3)  # 22.5 deg meets it at y = 520.7
    assert math.isclose(r[2], 100.0, abs_tol=1e-3)  # 45 deg passes above the corner (150, 530)
    assert r.shape == (16,)


def test_corner_hit():
    r = _radar([100.0, 100.0], math.pi / 4, [[150.0, 150.0, 200.0, 200.0]])
    assert math.isclose(r[0], 50.0 * math.sqrt(2), abs_tol=1e-3)


def test_boundary_is_seen():
    r = _radar([50.0, 500.0], math.pi, [])
    assert math.isclose(r[0], 50.0, abs_tol=1e-3)  # west wall
    assert math.isclose(r[8], 100.0, abs_tol=1e-3)  # east: open
    r = _radar([30.0, 30.0], 0.0, [])
    assert math.isclose(r[10], 30.0 * math.sqrt(2), abs_tol=1e-3)  # ray at 225 deg meets the corner
    assert math.isclose(r[12], 30.0, abs_tol=1e-3)  # south wall


def test_boundary_can_be_switched_off():
    p = P.replace(radar_sees_boundary=False)
    r = np.asarray(radar(jnp.array([[50.0, 500.0]]), jnp.array([math.pi]), jnp.zeros((0, 4)), p))[0]
    np.testing.assert_allclose(r, 100.0)


def test_nothing_in_range():
    r = _radar([500.0, 500.0], 0.3, [[700.0, 700.0, 770.0, 770.0]])
    np.testing.assert_allclose(r, 100.0)


def test_inside_obstacle_reads_zero():
    r = _radar([160.0, 490.0], 0.0, [[150.0, 480.0, 220.0, 520.0]])
    np.testing.assert_allclose(r, 0.0)


def _slab_reference(origin, dirs, rects, max_range, size):
    """The slab test with jnp.minimum / jnp.maximum throughout (NaN- and signed-zero-aware)."""
    ox, oy = origin[..., None, 0], origin[..., None, 1]
    ix, iy = _safe_inverse(dirs[..., 0]), _safe_inverse(dirs[..., 1])
    hit = jnp.full(dirs.shape[:-1], max_range)
    for xmin, ymin, xmax, ymax in rects:
        tx1, tx2, ty1, ty2 = (xmin - ox) * ix, (xmax - ox) * ix, (ymin - oy) * iy, (ymax - oy) * iy
        t_near = jnp.maximum(jnp.maximum(jnp.minimum(tx1, tx2), jnp.minimum(ty1, ty2)), 0.0)
        t_far = jnp.minimum(jnp.maximum(tx1, tx2), jnp.maximum(ty1, ty2))
        hit = jnp.minimum(hit, jnp.where(t_far >= t_near, t_near, BIG))
    wx = jnp.where(ix > 0, (size - ox) * ix, -ox * ix)
    wy = jnp.where(iy > 0, (size - oy) * iy, -oy * iy)
    return jnp.minimum(hit, jnp.maximum(jnp.minimum(wx, wy), 0.0))


def test_ray_cast_is_bitwise_the_jnp_min_max_slab_test():
    """Random origins, origins exactly on faces and corners, axis-parallel rays: the same bits
    (signs of zero included) as the slab test written with jnp.minimum / jnp.maximum."""
    rects = np.array([[150.0, 470.0, 220.0, 530.0], [300.0, 100.0, 420.0, 180.0], [600.0, 600.0, 700.0, 800.0]])  # fmt: skip
    rng = np.random.default_rng(0)
    on_faces = np.array([[150.0, 500.0], [220.0, 470.0], [300.0, 180.0], [420.0, 100.0], [650.0, 800.0],
                         [600.0, 600.0], [0.0, 0.0], [1000.0, 500.0], [160.0, 490.0]])  # fmt: skip
    origins = np.concatenate([on_faces, rng.uniform(-50.0, 1050.0, (400, 2))]).astype(np.float32)
    headings = np.concatenate([np.arange(len(on_faces)) * np.pi / 2, rng.uniform(-np.pi, np.pi, 400)])
    dirs = ray_directions(jnp.asarray(headings, jnp.float32), 16)
    rects_j = jnp.asarray(rects, jnp.float32)
    got = jax.jit(lambda o, d: ray_cast(o, d, rects_j, 100.0, 1000.0))(origins, dirs)
    want = jax.jit(lambda o, d: _slab_reference(o, d, rects_j, 100.0, 1000.0))(origins, dirs)
    assert np.any(np.asarray(want) == 0.0) and np.any(np.asarray(want) < 100.0)  # faces and hits exercised
    np.testing.assert_array_equal(np.asarray(got).view(np.uint32), np.asarray(want).view(np.uint32))
