"""SAC losses on tiny hand-computed batches (eq. 43, 45, 46)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.algorithms.sac import losses


def test_td_target_by_hand():
    reward = jnp.array([1.0, -2.0, 0.5])
    terminated = jnp.array([False, True, False])
    next_q = jnp.array([[3.0, 1.0, -1.0], [2.0, 4.0, -3.0]])  # twin [2, B]
    next_logp = jnp.array([0.5, -1.0, 2.0])
    alpha, gamma = 0.2, 0.95
    # min over twin: 2, 1, -3; soft values 2 - 0.1, 1 + 0.2, -3 - 0.4
    expected = [1.0 + 0.95 * 1.9, -2.0, 0.5 + 0.95 * (-3.4)]
    got = losses.td_target(reward, terminated, next_q, next_logp, alpha, gamma)
    assert [float(x) for x in got] == pytest.approx(expected, abs=1e-6)


def test_terminated_stops_bootstrapping_and_truncated_is_not_an_input():
    """Only `terminated` enters the target: a truncated step (terminated False) bootstraps."""
    args = dict(reward=jnp.array([1.0]), next_q=jnp.array([[5.0], [6.0]]), next_logp=jnp.array([0.0]), alpha=1.0, gamma=0.5)
    assert float(losses.td_target(terminated=jnp.array([True]), **args)[0]) == 1.0
    assert float(losses.td_target(terminated=jnp.array([False]), **args)[0]) == 1.0 + 0.5 * 5.0


def test_critic_loss_by_hand_and_target_is_held_fixed():
    q = jnp.array([[1.0, 2.0], [0.0, 4.0]])
    y = jnp.array([2.0, 2.0])
    # twin 1: ((1-2)^2 + 0)/2 = 0.5; twin 2: (4 + 4)/2 = 4
    assert float(losses.critic_loss(q, y)) == pytest.approx(4.5)
    g = jax.grad(lambda y: losses.critic_loss(q, y))(y)
    assert float(jnp.abs(g).max()) == 0.0


def test_actor_loss_by_hand():
    q = jnp.array([[1.0, 5.0], [2.0, 3.0]])
    logp = jnp.array([-1.0, 0.5])
    # mean(0.5 * logp - min q) = mean(-0.5 - 1, 0.25 - 3) = (-1.5 - 2.75) / 2
    assert float(losses.actor_loss(q, logp, 0.5)) == pytest.approx(-2.125)


def test_alpha_loss_and_its_gradient_by_hand():
    logp = jnp.array([-4.0, -2.0])  # entropy 3 on average
    log_alpha = jnp.log(0.5)
    target = -6.0  # -N dim(a) for N = 3 searchers
    # -alpha * mean(logp + target) = -0.5 * (-3 - 6) = 4.5
    assert float(losses.alpha_loss(log_alpha, logp, target)) == pytest.approx(4.5)
    # d/dlog_alpha = -alpha * mean(logp + target) = 4.5 > 0: entropy above target lowers alpha
    assert float(jax.grad(losses.alpha_loss)(log_alpha, logp, target)) == pytest.approx(4.5)
    # entropy below the target (logp high) raises alpha
    assert float(jax.grad(losses.alpha_loss)(log_alpha, jnp.array([8.0, 8.0]), target)) < 0
    assert math.isclose(float(losses.alpha_loss(0.0, jnp.array([6.0]), target)), 0.0, abs_tol=1e-7)


def test_anchor_pull_by_hand_over_the_active_searchers():
    q = jnp.array([[-2.0, 4.0], [-3.0, 1.0]])  # min over twin -3, 1: mean |.| = 2
    start = jnp.zeros((2, 2, 2))  # [B, N, D]
    mode = jnp.array([[[0.1, 0.2], [0.5, 0.0]], [[0.0, -0.3], [1.0, 1.0]]])
    # squared distances per searcher: 0.05, 0.25 | 0.09, 2.0
    assert float(losses.anchor_pull(q, mode, start)) == pytest.approx(2.0 * (0.05 + 0.25 + 0.09 + 2.0) / 4)
    active = jnp.array([[True, False], [True, False]])  # the second searcher absent from both worlds
    assert float(losses.anchor_pull(q, mode, start, active)) == pytest.approx(2.0 * (0.05 + 0.09) / 2)
    # the start and the critics are held fixed; the actions are pulled back towards the start
    g_mode, g_start, g_q = jax.grad(losses.anchor_pull, argnums=(1, 2, 0))(q, mode, start, active)
    assert float(jnp.abs(g_start).max()) == 0.0 and float(jnp.abs(g_q).max()) == 0.0
    np.testing.assert_allclose(g_mode[:, 0], 2.0 * 2.0 * mode[:, 0] / 2, rtol=1e-6)
    assert float(jnp.abs(g_mode[:, 1]).max()) == 0.0
