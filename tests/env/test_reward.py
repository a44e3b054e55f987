"""Each reward term of eq. 16-25 (the paper's reading) on constructed inputs, with the value worked out by hand."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.env import grid
from uavsearch.env.core import reset
from uavsearch.env.params import EnvParams
from uavsearch.env.reward import focused_reward, search_reward, track_reward, warning_penalty

from tests.helpers import STEP_ENV, discs_by_brute_force, state_with

P = EnvParams(reward="paper")


def test_search_reward_eq_16_18():
    # S_n = 50 cells, S_c = 700 cells grew from 650: 50/1e4 + 700/1.5e5
    assert math.isclose(float(search_reward(50.0, 700.0, 650.0, P)), 0.005 + 700 / 1.5e5, rel_tol=1e-6)
    # S_c shrank: the field-of-view term is negative
    assert math.isclose(float(search_reward(0.0, 600.0, 650.0, P)), -600 / 1.5e5, rel_tol=1e-6)


def test_track_reward_eq_19_21():
    pos = jnp.array([[100.0, 100.0], [200.0, 100.0]])
    prev = jnp.array([[90.0, 100.0], [200.0, 90.0]])
    heading = jnp.array([0.0, math.pi / 2])
    target = jnp.array([300.0, 100.0])
    # d = 200 (was 210) and 100 (was 100.5): both closer -> 100/200 + 100/100
    # headings vs bearing 0: cos 0 = 1 and cos(pi/2) = 0 -> 0.25 * 1
    r = float(track_reward(pos, prev, heading, target, target, P))
    assert math.isclose(r, 1.5 + 0.25, abs_tol=1e-5)
    # the first searcher moves away instead: its approach term flips sign
    r = float(track_reward(pos, jnp.array([[110.0, 100.0], [200.0, 90.0]]), heading, target, target, P))
    assert math.isclose(r, -0.5 + 1.0 + 0.25, abs_tol=1e-5)


def test_track_reward_team_sign():
    p = P.replace(tracking_sign="team")
    pos = jnp.array([[100.0, 100.0], [200.0, 100.0]])
    prev = jnp.array([[110.0, 100.0], [200.0, 90.0]])  # sum 300 now vs 190 + 100.5 before: farther
    r = float(track_reward(pos, prev, jnp.array([0.0, 0.0]), jnp.array([300.0, 100.0]), jnp.array([300.0, 100.0]), p))
    assert math.isclose(r, -(0.5 + 1.0) + 0.25 * 2, abs_tol=1e-5)


def test_focused_reward_eq_22_24():
    beta = jnp.array([500.0, 500.0])
    pos, prev = jnp.array([[500.0, 400.0]]), jnp.array([[500.0, 390.0]])
    # closer to beta at d = 100: +100/100; 5 s lost: r = 60 m, S_s = 5000 m^2 -> 1.2 * 5000 / (pi 3600)
    r = float(focused_reward(pos, prev, beta, 5.0, 5000.0, 50.0, 40.0, P))
    assert math.isclose(r, 1.0 + 1.2 * 5000 / (math.pi * 3600), rel_tol=1e-5)
    r = float(focused_reward(pos, prev, beta, 5.0, 5000.0, 30.0, 40.0, P))  # S_s shrank
    assert math.isclose(r, 1.0 - 1.2 * 5000 / (math.pi * 3600), rel_tol=1e-5)


def test_in_and_out_of_beta_nets_reward_as_written_and_nothing_as_a_difference():
    """A searcher steps from 10 m off beta to 2 m off and back: a closed loop."""
    beta = jnp.array([500.0, 500.0])
    far, near = jnp.array([[510.0, 500.0]]), jnp.array([[500.0, 502.0]])

    def loop(p):
        return sum(float(focused_reward(b, a, beta, 5.0, 0.0, 0.0, 0.0, p)) for a, b in ((far, near), (near, far)))

    # as written the reward is taken at the new distance: +100/2 on the way in, -100/10 on the way out
    assert math.isclose(loop(P), 100 / 2 - 100 / 10, rel_tol=1e-5)
    # as a potential difference it telescopes: (100/2 - 100/10) + (100/10 - 100/2) = 0
    assert math.isclose(loop(P.replace(approach_reward="difference")), 0.0, abs_tol=1e-4)
    r = float(focused_reward(near, far, beta, 5.0, 0.0, 0.0, 0.0, P.replace(approach_reward="difference")))
    assert math.isclose(r, 100 / 2 - 100 / 10, rel_tol=1e-5)
    # linear: C3/R per metre closed over v_max dt = 100 / (200 * 11) per metre; the loop nets 0
    linear = P.replace(approach_reward="linear")
    assert math.isclose(loop(linear), 0.0, abs_tol=1e-4)
    r = float(focused_reward(near, far, beta, 5.0, 0.0, 0.0, 0.0, linear))
    assert math.isclose(r, 100 / (200 * 11) * (10 - 2), rel_tol=1e-5)


def test_distances_and_lost_time_are_clamped():
    beta = jnp.array([500.0, 500.0])
    r = float(focused_reward(jnp.array([[500.0, 500.2]]), jnp.array([[500.0, 510.0]]), beta, 0.0, 0.0, 0.0, 0.0, P))
    assert math.isclose(r, 100.0, rel_tol=1e-5)  # d clamped to 1 m; ratio 0 with t_lost clamped to dt


def test_warning_penalty_eq_25():
    radar = jnp.full((3, 16), 100.0).at[0, 3].set(10.0).at[1, 0].set(30.0).at[2, 7].set(24.0)
    # only returns below 25 m count: 0.02 (10 - 25) + 0.02 (24 - 25)
    assert math.isclose(float(warning_penalty(radar, P)), -0.3 - 0.02, abs_tol=1e-6)


def test_step_reward_in_search_phase_matches_independent_count():
    """The whole step's reward in the search phase: S_n and S_c by brute force, no warning."""
    p = P  # no obstacles
    pos = np.array([[500.0, 500.0], [520.0, 500.0], [500.0, 520.0]])
    state = state_with(p, pos=pos, heading=[0.0, 0.0, 0.0], speed=[10.0, 10.0, 10.0],
                       target_pos=[[950.0, 60.0]], radar=np.full((3, 16), 100.0))  # fmt: skip
    # explored: only the start discs (from reset); S_c(prev) = the reset's union area
    obs, new, r, term, trunc, info = STEP_ENV(jax.random.PRNGKey(1), state, jnp.zeros((3, 2)), p)
    now = discs_by_brute_force(pos + [10.0, 0.0])
    before = np.asarray(grid.unpack(state.explored, 100))
    s_n, s_c = np.sum(now & ~before), np.sum(now)
    sign = 1.0 if s_c >= float(state.union_area) else -1.0
    assert int(new.phase) == 0 and not bool(term | trunc)
    assert math.isclose(float(r), s_n / 1e4 + sign * s_c / 1.5e5, rel_tol=1e-5)


@pytest.mark.parametrize("unit,scale", [("cell", 1.0), ("m2", 100.0)])
def test_area_unit(unit, scale):
    p = EnvParams(area_unit=unit, reward="paper")
    _, s = reset(jax.random.PRNGKey(0), p)
    assert math.isclose(float(s.union_area), float(grid.count(s.explored)) * scale)
