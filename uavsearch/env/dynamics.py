"""Searcher kinematics (eq. 1, 11) with the action and speed bounds of Table 1."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.env.geometry import wrap_angle


def clip_actions(actions: jax.Array, params) -> jax.Array:
    """Clip [N, 2] physical actions (a_v m/s^2, a_theta rad/s) to their bounds."""
    bound = jnp.array([params.accel_max, params.turn_rate_max], dtype=jnp.float32)
    return jnp.clip(actions, -bound, bound)


def scale_actions(unit_actions: jax.Array, params) -> jax.Array:
    """Map actions u in [-1, 1]^2 to physical units (a_v, a_theta), as `params.accel_action` says.

    "symmetric": a_v = u_v accel_max. "thrust": a_v = accel_max clip(1 + 2 u_v, -1, 1), so the zero
    action (a Gaussian actor's start) holds full speed, which tracking a faster evader needs.
    """
    bound = jnp.array([params.accel_max, params.turn_rate_max], dtype=jnp.float32)
    u = jnp.clip(unit_actions, -1.0, 1.0)
    if params.accel_action == "thrust":
        u = u.at[..., 0].set(jnp.clip(1.0 + 2.0 * u[..., 0], -1.0, 1.0))
    return u * bound


def unscale_actions(actions: jax.Array, params, margin: float = 0.97) -> jax.Array:
    """Actions u in [-margin, margin]^2 that `scale_actions` maps to physical `actions` (a regression target).

    The inverse of `scale_actions` where it has one, the bounds pulled in to +-margin so that a tanh
    output can reach them; under "thrust" every u_v >= 0 is full thrust, and full thrust maps to the
    middle of that range, u_v = 0.5, which a spread around it keeps.
    """
    bound = jnp.array([params.accel_max, params.turn_rate_max], dtype=jnp.float32)
    u = jnp.clip(actions / bound, -1.0, 1.0)
    if params.accel_action == "thrust":
        u_v = u[..., 0]
        u = u.at[..., 0].set(jnp.where(u_v >= 1.0 - 1e-6, 0.5, (u_v - 1.0) / 2.0))
    return jnp.clip(u, -margin, margin)


def move_searchers(pos, heading, speed, actions, params):
    """One Euler step: v += a_v dt (clipped), theta += a_theta dt, p += v (cos, sin) dt.

    Args:
      pos: [N, 2]; heading, speed: [N]; actions: [N, 2] physical units (clipped here).
    Returns:
      (pos, heading, speed) after the step.
    """
    a = clip_actions(actions, params)
    speed = jnp.clip(speed + a[:, 0] * params.dt, params.speed_min, params.speed_max)
    heading = wrap_angle(heading + a[:, 1] * params.dt)
    step = speed[:, None] * jnp.stack([jnp.cos(heading), jnp.sin(heading)], -1) * params.dt
    return pos + step, heading, speed
