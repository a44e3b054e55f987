"""Termination and truncation: collision, proximity, departure, success after exactly T_s, timeout."""

import math

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.env.core import reset
from uavsearch.env.params import EnvParams
from uavsearch.env.reward import track_reward, warning_penalty
from tests.helpers import STEP, STEP_ENV, state_with

FAR = [[900.0, 900.0]]


def _one(p, **fields):
    s = state_with(p, target_pos=fields.pop("target_pos", FAR), **fields)
    return STEP_ENV(jax.random.PRNGKey(0), s, jnp.zeros((p.n_agents, 2)), p)


def test_obstacle_collision(s0):
    # S0's first square spans 215..285; a searcher at x = 205 heading east reaches its face
    _, s, r, term, trunc, info = _one(s0, pos=[[205.0, 250.0], [80.0, 100.0], [100.0, 80.0]], heading=[0.0, 0.0, 0.0])
    assert bool(term) and not bool(trunc) and bool(info["collision"]) and not bool(info["departure"])
    assert float(r) < -99.0  # crash_reward = -100 plus small shaping terms


def test_no_collision_one_step_short(s0):
    _, s, r, term, trunc, info = _one(s0, pos=[[204.0, 250.0], [80.0, 100.0], [100.0, 80.0]], heading=[0.0, 0.0, 0.0])
    assert not bool(term) and not bool(info["collision"])


def test_searchers_closer_than_one_metre():
    p = EnvParams()
    _, _, _, term, _, info = _one(p, pos=[[500.0, 500.0], [500.5, 500.0], [100.0, 80.0]], heading=[0.0, 0.0, 0.0])
    assert bool(term) and bool(info["collision"])
    _, _, _, term, _, info = _one(p, pos=[[500.0, 500.0], [501.5, 500.0], [100.0, 80.0]], heading=[0.0, 0.0, 0.0])
    assert not bool(term) and not bool(info["collision"])


def test_departure():
    p = EnvParams()
    _, _, r, term, _, info = _one(p, pos=[[995.0, 500.0], [80.0, 100.0], [100.0, 80.0]], heading=[0.0, 0.0, 0.0])
    assert bool(term) and bool(info["departure"]) and not bool(info["collision"])


def test_success_after_exactly_ten_seconds_of_detection():
    p = EnvParams(reward="paper")
    s = state_with(p, target_pos=[[150.0, 150.0]])
    for k in range(1, 11):
        prev = s._replace(target_pos=jnp.asarray(s.pos[0:1] + 60.0))  # well inside the 200 m disc
        _, s, r, term, trunc, info = STEP_ENV(jax.random.PRNGKey(k), prev, jnp.zeros((3, 2)), p)
        assert int(s.detect_steps) == k
        assert bool(term) == (k == 10) and bool(info["success"]) == (k == 10)
        assert not bool(trunc)
    # the tenth step pays r_success on top of the tracking terms (eq. 19-21, 25)
    shaping = track_reward(s.pos, prev.pos, s.heading, s.target_pos[0], prev.target_pos[0], p)
    shaping = shaping + warning_penalty(s.radar, p)
    assert math.isclose(float(r), 10.0 + float(shaping), abs_tol=1e-4)


def test_timeout_truncates_with_the_fall_penalty():
    p = EnvParams(reward="paper")
    base = state_with(p, target_pos=FAR)
    _, _, r_mid, _, _, _ = STEP_ENV(jax.random.PRNGKey(0), base._replace(t=jnp.int32(100)), jnp.zeros((3, 2)), p)
    _, s, r, term, trunc, _ = STEP_ENV(jax.random.PRNGKey(0), base._replace(t=jnp.int32(139)), jnp.zeros((3, 2)), p)
    assert bool(trunc) and not bool(term) and int(s.t) == 140
    assert math.isclose(float(r) - float(r_mid), -10.0, abs_tol=1e-4)


def test_true_final_observation_survives_auto_reset():
    p = EnvParams()
    s = state_with(p, target_pos=FAR, pos=[[500.0, 500.0], [520.0, 500.0], [500.0, 520.0]])._replace(t=jnp.int32(139))
    key = jax.random.PRNGKey(7)
    obs, s_out, r, term, trunc, info = STEP(key, s, jnp.zeros((3, 2)), p)
    k_step, k_reset = jax.random.split(key)
    obs_end, s_end, *_ = STEP_ENV(k_step, s, jnp.zeros((3, 2)), p)
    obs_new, s_new = reset(k_reset, p)
    assert bool(trunc)
    # equal up to float rounding between separately compiled programs; the two differ by O(1)
    np.testing.assert_allclose(np.asarray(info["final_obs"]), np.asarray(obs_end), atol=1e-6)
    np.testing.assert_allclose(np.asarray(obs), np.asarray(obs_new), atol=1e-6)
    assert np.abs(np.asarray(obs_end) - np.asarray(obs_new)).max() > 0.1
    assert int(s_out.t) == 0 and int(info["final_state"].t) == 140
    np.testing.assert_array_equal(np.asarray(s_out.target_pos), np.asarray(s_new.target_pos))


def test_auto_reset_layout_drawn_or_kept():
    """A reset in S3 draws new obstacles and the state's free cells follow them; a fixed layout (S0) keeps the
    world's, which `step` leaves unpicked."""
    from uavsearch.env import grid, make
    from uavsearch.env.world import bind

    for name, drawn in (("S3", True), ("S0", False)):
        p = make(name, "random")
        _, s = reset(jax.random.PRNGKey(1), p)
        s = s._replace(t=jnp.int32(p.max_steps - 1))
        _, s_out, _, _, trunc, _ = STEP(jax.random.PRNGKey(2), s, jnp.zeros((p.n_agents, 2)), p)
        assert bool(trunc) and int(s_out.t) == 0
        want_free = grid.free_bits(s_out.obstacles, p.grid_cells, p.cell_size)
        np.testing.assert_array_equal(np.asarray(s_out.free), np.asarray(want_free))
        moved = not np.array_equal(np.asarray(s_out.obstacles), np.asarray(s.obstacles))
        assert moved == drawn, name
        if not drawn:
            np.testing.assert_array_equal(np.asarray(s_out.free), np.asarray(bind(p).world.free))
