"""The team reward of §4.2.4, eq. 16-25, one function per phase plus the warning penalty.

Shape legend: N searchers. Areas are in `params.area_unit` (cells by default).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.env.geometry import length, relative_sin_cos
from uavsearch.env.state import FOCUSED, SEARCH, TRACK


def search_reward(new_area, union_area, prev_union_area, params) -> jax.Array:
    """eq. 16-18: S_n / C1 + s * S_c / C2, s = +1 when S_c did not shrink."""
    sign = jnp.where(union_area >= prev_union_area, 1.0, -1.0)
    return new_area / params.c1 + sign * union_area / params.c2


def _approach(dist, prev_dist, params) -> jax.Array:
    """eq. 19/22: sum_i +-C3 / d_i, + where the distance decreased (per agent or as a team).

    With approach_reward="difference": sum_i C3 / d_i - C3 / d_i(prev), zero around any closed loop.
    With approach_reward="linear": sum_i C3 / R * (d_i(prev) - d_i) / (v_max dt), also a potential
    difference (of -d), worth C3 / R per searcher closing at full speed -- the paper's term at d = R.
    """
    d = jnp.maximum(dist, 1.0)
    if params.approach_reward == "difference":
        return jnp.sum(params.c3 / d - params.c3 / jnp.maximum(prev_dist, 1.0))
    if params.approach_reward == "linear":
        scale = params.c3 / (params.sensing_radius * params.speed_max * params.dt)
        return scale * jnp.sum(prev_dist - dist)
    if params.tracking_sign == "team":
        sign = jnp.where(jnp.sum(dist) < jnp.sum(prev_dist), 1.0, -1.0)
    else:
        sign = jnp.where(dist < prev_dist, 1.0, -1.0)
    return jnp.sum(sign * params.c3 / d)


def track_reward(pos, prev_pos, heading, target, prev_target, params) -> jax.Array:
    """eq. 19-21: approach term plus sum_i C4 cos(theta_i - rho_ie).

    Args:
      pos, prev_pos: [N, 2] searchers now and one step before; heading: [N];
      target, prev_target: [2] the evader now and one step before.
    """
    gap = target - pos
    dist = length(gap)
    prev_dist = length(prev_target - prev_pos)
    _, cos_off = relative_sin_cos(gap, heading)  # cos(theta_i - rho_ie), without atan2
    return _approach(dist, prev_dist, params) + jnp.sum(params.c4 * cos_off)


def focused_reward(pos, prev_pos, beta, lost_time, covered_m2, covered, prev_covered, params):
    """eq. 22-24: approach to beta plus s * C5 * S_s / (pi (t_lost v_e)^2).

    Args:
      beta: [2] last known position; lost_time: [] seconds since the loss (clamped >= dt);
      covered_m2: S_s in m^2 (for the ratio); covered, prev_covered: S_s now and before.
    """
    dist = length(beta - pos)
    prev_dist = length(beta - prev_pos)
    radius = jnp.maximum(lost_time, params.dt) * params.evader_speed
    sign = jnp.where(covered >= prev_covered, 1.0, -1.0)
    ratio = covered_m2 / (jnp.pi * radius**2)
    return _approach(dist, prev_dist, params) + sign * params.c5 * ratio


def warning_penalty(radar: jax.Array, params) -> jax.Array:
    """eq. 25: sum_i min(C6 (lambda_i - delta_w), 0), lambda_i the shortest return ([N, R])."""
    shortest = jnp.min(radar, axis=-1)
    return jnp.sum(jnp.minimum(params.c6 * (shortest - params.warning_distance), 0.0))


def phase_reward(phase, search_r, track_r, focused_r) -> jax.Array:
    """Pick the term of the phase at the end of the step."""
    return jnp.select([phase == SEARCH, phase == TRACK, phase == FOCUSED], [search_r, track_r, focused_r])


def team_reward(state, pos, heading, target_pos, new_area, union_area, phases, radar, params) -> jax.Array:
    """The step's reward before the terminal terms: the phase's term (eq. 16-24) plus the warning (eq. 25).

    Args:
      state: the state at the step's start; pos [N, 2], heading [N]: the searchers after moving;
      target_pos: [T, 2] the targets after moving; new_area, union_area: S_n and S_c of this step;
      phases: the task stage's PhaseUpdate (phase, beta, loss time, S_s); radar: [N, R] returns now.
    """
    search_r = search_reward(new_area, union_area, state.union_area, params)
    track_r = track_reward(pos, state.pos, heading, target_pos[0], state.target_pos[0], params)
    focused_r = focused_reward(pos, state.pos, phases.last_known, phases.lost_steps * params.dt, phases.suspected_m2,
                               phases.suspected_area, state.suspected_area, params)  # fmt: skip
    return phase_reward(phases.phase, search_r, track_r, focused_r) + warning_penalty(radar, params)
