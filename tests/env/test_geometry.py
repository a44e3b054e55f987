"""Radar distances against hand geometry: obstacle face, corner, boundary, nothing in range."""

import math

import jax.numpy as jnp
import numpy as np

from uavsearch.env.geometry import radar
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
