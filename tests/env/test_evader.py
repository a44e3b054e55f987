"""Evader invariants over >= 100,000 vmapped random steps, and the evasive flight direction."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavsearch.env import make
from uavsearch.env.batched import random_rollout
from uavsearch.env.evader import move_evader
from uavsearch.env.geometry import wrap_angle
from uavsearch.env.params import EnvParams

N_ENVS, N_STEPS = 512, 200  # 102,400 evader steps per scenario


def _random_run(params, key):
    """Per step: previous and new evader positions, obstacles, seen flags and reset flags."""

    def collect(s, out):
        s2, info = out[1], out[5]
        fin = info["final_state"]
        return s.target_pos[:, 0], fin.target_pos[:, 0], fin.obstacles, s.seen, s2.target_pos[:, 0], s2.obstacles

    # mostly straight flight (actions within 20% of the bounds) so that the evader is often seen
    return jax.jit(lambda k: random_rollout(k, params, N_ENVS, N_STEPS, collect, scale=0.2))(key)


@pytest.mark.parametrize("scenario,evader", [("S0", "evasive"), ("S3", "random")])
def test_evader_invariants(scenario, evader):
    p = make(scenario, evader)
    run = _random_run(p, jax.random.PRNGKey(0))
    before, after, obstacles, seen, respawn, new_obstacles = (np.asarray(x) for x in run)
    # each position against the obstacles of its own episode (S3 draws new ones at a reset)
    pts = np.concatenate([after.reshape(-1, 2), respawn.reshape(-1, 2)])
    rects = np.concatenate([obstacles.reshape(-1, p.n_obstacles, 4), new_obstacles.reshape(-1, p.n_obstacles, 4)])
    assert pts.shape[0] >= 2 * 100_000
    inside = (pts[:, None, 0] >= rects[..., 0]) & (pts[:, None, 0] <= rects[..., 2]) & (
        pts[:, None, 1] >= rects[..., 1]) & (pts[:, None, 1] <= rects[..., 3])  # fmt: skip
    assert not inside.any(), "evader inside an obstacle"
    assert (pts >= 0).all() and (pts <= p.size).all(), "evader outside the area"
    speed = np.linalg.norm(after - before, axis=-1) / p.dt
    np.testing.assert_allclose(speed, 12.0, atol=1e-3)
    assert seen.mean() > 0.01  # the run really exercises the seen (fleeing) branch


def test_evasive_turns_away_from_the_nearest_searcher_by_hand():
    p = EnvParams(evader="evasive")  # no obstacles
    searchers = jnp.array([[400.0, 500.0], [100.0, 900.0], [900.0, 100.0]])
    pos, heading = move_evader(jax.random.PRNGKey(0), jnp.array([500.0, 500.0]), jnp.float32(math.pi / 2), searchers, True, jnp.zeros((0, 4)), p)
    # flee direction is 0 (east); the turn is limited to pi/3: heading pi/2 -> pi/6
    assert math.isclose(float(heading), math.pi / 6, abs_tol=1e-5)
    np.testing.assert_allclose(pos, [500 + 12 * math.cos(math.pi / 6), 500 + 12 * math.sin(math.pi / 6)], atol=1e-3)
    pos, heading = move_evader(jax.random.PRNGKey(1), pos, heading, searchers, True, jnp.zeros((0, 4)), p)
    assert abs(float(wrap_angle(heading - math.atan2(pos[1] - 500.0, pos[0] - 400.0)))) < 0.1


@settings(max_examples=60, deadline=None)
@given(st.floats(100, 900), st.floats(100, 900), st.floats(-math.pi, math.pi), st.floats(0, 2 * math.pi), st.floats(30, 190))
def test_evasive_heading_converges_to_flight_direction(x, y, heading, angle, dist):
    p = EnvParams(evader="evasive")
    me = jnp.array([x, y], jnp.float32)
    nearest = me - dist * jnp.array([math.cos(angle), math.sin(angle)], jnp.float32)
    searchers = jnp.stack([nearest, nearest + 2000.0, nearest - 2000.0])
    _, new = move_evader(jax.random.PRNGKey(0), me, jnp.float32(heading), searchers, True, jnp.zeros((0, 4)), p)
    before = abs(float(wrap_angle(heading - angle)))
    after = abs(float(wrap_angle(new - angle)))
    assert after <= max(before - math.pi / 3, 0.0) + 1e-4


def _boxed_in(half: float):
    """Four rectangles around a free square of side 2 * half centred on (500, 500)."""
    lo, hi = 500.0 - half, 500.0 + half
    return jnp.array([[lo - 20, lo - 20, lo, hi + 20], [hi, lo - 20, hi + 20, hi + 20],
                      [lo, lo - 20, hi, lo], [lo, hi, hi, hi + 20]])  # fmt: skip


def test_fallback_rule_as_documented():
    """A blocked step takes the nearest free of 16 headings pi/8 apart, beyond the turn limit if need be;
    with every heading blocked the evader stays put for the step (the README's evader row)."""
    p = EnvParams(evader="random", evader_random_turn=0.0)
    far = jnp.array([[50.0, 50.0], [60.0, 50.0], [50.0, 60.0]])
    here = jnp.array([500.0, 500.0])
    # a 16 m free square: every point 12 m away lies beyond 7.5 m in x or y, inside a rectangle's margin
    pos, heading = move_evader(jax.random.PRNGKey(0), here, jnp.float32(0.3), far, False, _boxed_in(8.0), p)
    np.testing.assert_array_equal(np.asarray(pos), np.asarray(here))
    assert math.isclose(float(heading), 0.3, abs_tol=1e-6)
    # a wall 6 m ahead across the whole area: the turn-limited heading is blocked, so the step turns further
    wall = jnp.array([[506.0, 0.0, 600.0, 1000.0]])
    pos, heading = move_evader(jax.random.PRNGKey(0), here, jnp.float32(0.0), far, False, wall, p)
    assert abs(float(wrap_angle(heading))) > math.pi / 3 + 1e-3
    assert math.isclose(float(jnp.linalg.norm(pos - here)), 12.0, rel_tol=1e-5) and float(pos[0]) < 506.0
