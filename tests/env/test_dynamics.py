"""Kinematics and clipping against hand-computed steps (eq. 1, 11, Table 1)."""

import math

import jax.numpy as jnp
import numpy as np

from uavsearch.env.dynamics import move_searchers, scale_actions, unscale_actions
from uavsearch.env.params import EnvParams

P = EnvParams(accel_action="symmetric")  # a_v = u accel_max


def _move(pos, heading, speed, action):
    out = move_searchers(jnp.array([pos]), jnp.array([heading]), jnp.array([speed]), jnp.array([action]), P)
    return [np.asarray(x)[0] for x in out]


def test_step_inside_bounds():
    pos, heading, speed = _move([100.0, 100.0], 0.0, 10.0, [0.5, 0.2])
    assert math.isclose(float(speed), 10.5, abs_tol=1e-6)
    assert math.isclose(float(heading), 0.2, abs_tol=1e-6)
    np.testing.assert_allclose(pos, [100 + 10.5 * math.cos(0.2), 100 + 10.5 * math.sin(0.2)], atol=1e-4)


def test_actions_are_clipped():
    pos, heading, speed = _move([500.0, 500.0], 0.0, 10.0, [5.0, 3.0])
    assert math.isclose(float(speed), 11.0, abs_tol=1e-6)  # a_v clipped to 1
    assert math.isclose(float(heading), math.pi / 3, abs_tol=1e-6)  # a_theta clipped to pi/3
    np.testing.assert_allclose(pos, [500 + 11 * math.cos(math.pi / 3), 500 + 11 * math.sin(math.pi / 3)], atol=1e-4)
    _, heading, _ = _move([500.0, 500.0], 0.0, 10.0, [0.0, -3.0])
    assert math.isclose(float(heading), -math.pi / 3, abs_tol=1e-6)


def test_speed_is_clipped_to_9_11():
    _, _, fast = _move([500.0, 500.0], 0.0, 11.0, [1.0, 0.0])
    _, _, slow = _move([500.0, 500.0], 0.0, 9.0, [-1.0, 0.0])
    assert float(fast) == 11.0 and float(slow) == 9.0


def test_heading_wraps_to_minus_pi_pi():
    _, heading, _ = _move([500.0, 500.0], math.pi - 0.1, 10.0, [0.0, 0.5])
    assert math.isclose(float(heading), -math.pi + 0.4, abs_tol=1e-5)


def test_normalised_actions_scale_to_table_1():
    np.testing.assert_allclose(scale_actions(jnp.array([[1.0, -1.0], [0.5, 2.0]]), P), [[1.0, -math.pi / 3], [0.5, math.pi / 3]], atol=1e-6)


def test_thrust_parameterisation_puts_full_thrust_at_the_zero_action():
    u = jnp.array([[0.0, 0.0], [-1.0, 0.5], [-0.5, -1.0], [-0.25, 0.0], [0.7, 0.0]])
    np.testing.assert_allclose(scale_actions(u, P)[:, 0], [0.0, -1.0, -0.5, -0.25, 0.7])  # symmetric: a_v = u
    assert EnvParams().accel_action == "thrust"  # the default
    thrust = np.asarray(scale_actions(u, P.replace(accel_action="thrust")))
    np.testing.assert_allclose(thrust[:, 0], [1.0, -1.0, 0.0, 0.5, 1.0])  # a_v = clip(1 + 2u, -1, 1)
    np.testing.assert_allclose(thrust[:, 1], np.asarray(u[:, 1]) * P.turn_rate_max, rtol=1e-6)


def test_unscale_actions_inverts_scale_actions_inside_the_margin():
    rng = np.random.default_rng(0)
    for mapping in ("symmetric", "thrust"):
        p = P.replace(accel_action=mapping)
        bound = np.array([p.accel_max, p.turn_rate_max])
        physical = rng.uniform(-0.9, 0.9, (50, 2)) * bound  # thrust: u_v = (x - 1) / 2 stays inside 0.97
        u = unscale_actions(jnp.asarray(physical, jnp.float32), p)
        assert np.all(np.abs(np.asarray(u)) <= 0.97)
        np.testing.assert_allclose(scale_actions(u, p), physical, atol=1e-5)
    thrust = P.replace(accel_action="thrust")
    full = jnp.array([[thrust.accel_max, thrust.turn_rate_max], [-thrust.accel_max, -2 * thrust.turn_rate_max]])
    u = np.asarray(unscale_actions(full, thrust))
    # full thrust: the middle of the saturated u_v >= 0; full brake u_v = -1 and a saturated turn: the margin
    np.testing.assert_allclose(u, [[0.5, 0.97], [-0.97, -0.97]], atol=1e-6)
    np.testing.assert_allclose(scale_actions(jnp.asarray(u[:1]), thrust)[0, 0], thrust.accel_max)
