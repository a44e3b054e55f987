"""The aligned reading (the default): outcome + warning + potential-based shaping, checked by hand and by telescoping."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.env import grid, make
from uavsearch.env.params import EnvParams
from uavsearch.env.reward import estimate_distance, warning_penalty
from uavsearch.env.state import FOCUSED, SEARCH, TRACK
from uavsearch.evaluation.rollout import _episode
from uavsearch.policy import random_policy

from tests.helpers import STEP_ENV, discs_by_brute_force, state_with

P = EnvParams()  # no obstacles, the aligned reading


def test_the_default_reading_is_aligned():
    assert P.reward == "aligned" and make("S0").reward == "aligned"


def test_estimate_distance_by_phase():
    pos = [[100.0, 100.0], [400.0, 100.0], [900.0, 900.0]]
    s = state_with(P, pos=pos, target_pos=[[100.0, 200.0]], last_known=[400.0, 400.0], lost_steps=10)
    d_track = np.asarray(estimate_distance(s._replace(phase=jnp.int32(TRACK)), P))
    np.testing.assert_allclose(d_track, [100.0, math.hypot(300, 100), 500.0], rtol=1e-6)  # capped at size / 2
    # focused: to the suspected disc of radius 12 m/s * 10 s = 120 m around beta, 0 inside it
    d_focus = np.asarray(estimate_distance(s._replace(phase=jnp.int32(FOCUSED)), P))
    np.testing.assert_allclose(d_focus, [math.hypot(300, 300) - 120, 300 - 120, 500.0], rtol=1e-6)  # the last capped
    d_search = np.asarray(estimate_distance(s._replace(phase=jnp.int32(SEARCH)), P))
    np.testing.assert_allclose(d_search, [500.0] * 3)


def test_search_step_pays_the_difference_of_the_explored_share():
    """In search only the explored share moves: r = w_e (E' - E) (plain differences by default), E counted here by brute force."""
    pos = np.array([[500.0, 500.0], [520.0, 500.0], [500.0, 520.0]])
    state = state_with(P, pos=pos, heading=[0.0, 0.0, 0.0], speed=[10.0, 10.0, 10.0],
                       target_pos=[[950.0, 60.0]], radar=np.full((3, 16), 100.0))  # fmt: skip
    _, new, r, term, trunc, _ = STEP_ENV(jax.random.PRNGKey(1), state, jnp.zeros((3, 2)), P)
    now = discs_by_brute_force(pos + [10.0, 0.0])
    before = np.asarray(grid.unpack(state.explored, 100))
    e0, e1 = before.sum() / 1e4, (before | now).sum() / 1e4
    assert int(new.phase) == SEARCH and not bool(term | trunc)
    assert math.isclose(float(r), 100.0 * (e1 - e0), rel_tol=1e-5, abs_tol=1e-6)
    _, _, r, _, _, _ = STEP_ENV(jax.random.PRNGKey(1), state, jnp.zeros((3, 2)), P.replace(shaping_gamma=0.95))
    assert math.isclose(float(r), 100.0 * (0.95 * e1 - e0), rel_tol=1e-5, abs_tol=1e-6)


@pytest.mark.parametrize("g", [1.0, 0.95])
def test_shaping_telescopes_over_whole_episodes(g):
    """sum_t g^t (r_t - outcome_t - warning_t) = g^T Phi(s_T) - Phi(s_0), Phi(s_T) = 0 after a termination:
    no path, loop or phase switch earns shaping beyond where it ends."""
    from uavsearch.env.phases import task_of
    from uavsearch.env.reward import potential

    p = make("S0", "evasive", shaping_gamma=g)
    task = task_of(p)

    def one(k):
        rec, (s0, traj) = _episode(k, random_policy(p), p, True)
        t = jnp.arange(p.max_steps)
        alive = t < rec.length
        last = rec.length - 1
        warn = jax.vmap(lambda radar: warning_penalty(radar, p))(traj.state.radar)
        outcome = jnp.where(rec.success, p.success_reward, 0.0) + jnp.where(rec.collision | rec.departure,
                                                                            p.crash_reward, 0.0)  # fmt: skip
        outcome_t = jnp.where(t == last, outcome, 0.0)
        shaping = jnp.sum(jnp.where(alive, g**t * (traj.reward - outcome_t - warn), 0.0))
        final = jax.tree.map(lambda x: x[last], traj.state)
        terminated = rec.success | rec.collision | rec.departure
        phi_end = jnp.where(terminated, 0.0, potential(final, task.progress(final, p), p))
        return shaping, g**rec.length * phi_end - potential(s0, task.progress(s0, p), p)

    lhs, rhs = jax.jit(jax.vmap(one))(jax.random.split(jax.random.PRNGKey(5), 32))
    np.testing.assert_allclose(np.asarray(lhs), np.asarray(rhs), atol=1e-2)  # float32 sums of ~100 terms
    assert np.all(np.isfinite(np.asarray(lhs)))


def test_success_pays_the_success_reward_and_gives_back_the_potential():
    from uavsearch.env.phases import task_of
    from uavsearch.env.reward import potential

    s = state_with(P, target_pos=[[150.0, 150.0]])
    for k in range(1, 11):
        prev = s._replace(target_pos=jnp.asarray(s.pos[0:1] + 60.0))  # well inside the 200 m disc
        _, s, r, term, trunc, info = STEP_ENV(jax.random.PRNGKey(k), prev, jnp.zeros((3, 2)), P)
        assert bool(term) == (k == 10) and bool(info["success"]) == (k == 10)
    # Phi(s') = 0 once terminated: the step pays 100 + warning - Phi(s), Phi(s) with 9 of the 10 detection steps
    phi = potential(prev, task_of(P).progress(prev, P), P)
    assert math.isclose(float(task_of(P).progress(prev, P)), 0.9, rel_tol=1e-6)
    assert math.isclose(float(r), 100.0 + float(warning_penalty(s.radar, P)) - float(phi), abs_tol=1e-4)


def test_timeout_pays_the_timeout_reward_and_keeps_the_potential():
    p = P.replace(timeout_reward=-5.0)
    base = state_with(p, target_pos=[[900.0, 900.0]])
    _, _, r_mid, _, _, _ = STEP_ENV(jax.random.PRNGKey(0), base._replace(t=jnp.int32(100)), jnp.zeros((3, 2)), p)
    _, s, r, term, trunc, _ = STEP_ENV(jax.random.PRNGKey(0), base._replace(t=jnp.int32(139)), jnp.zeros((3, 2)), p)
    assert bool(trunc) and not bool(term)
    assert math.isclose(float(r) - float(r_mid), -5.0, abs_tol=1e-4)  # Phi does not depend on t


def test_a_timeout_can_give_back_the_potential():
    from uavsearch.env.phases import task_of
    from uavsearch.env.reward import potential

    p = P.replace(shaping_zero_at_timeout=True)
    base = state_with(p, target_pos=[[900.0, 900.0]])._replace(t=jnp.int32(139))
    _, s, r, _, trunc, _ = STEP_ENV(jax.random.PRNGKey(0), base, jnp.zeros((3, 2)), p)
    _, _, r_keep, _, _, _ = STEP_ENV(jax.random.PRNGKey(0), base, jnp.zeros((3, 2)), P)
    assert bool(trunc)
    phi_end = float(potential(s, task_of(p).progress(s, p), p))
    assert math.isclose(float(r), float(r_keep) - phi_end, rel_tol=1e-5, abs_tol=1e-4)
