"""The team reward: the paper's reading (§4.2.4, eq. 16-25) and the task-aligned reading (the default).

`REWARDS` holds every reading and `reward_of` pays the one the world names. "paper" pays one term per phase plus the warning penalty,
then r_success / r_fall (`paper_reading`); its areas are in `params.area_unit`. Its level terms
(S_c / C2 in search, the C5 coverage ratio, the C4 cosine) pay every step that the task is not
finished, so at gamma = 0.95 a policy earns more by not finishing (docs/training.md).
"aligned" pays the outcome (success_reward, crash_reward, timeout_reward) plus the warning
penalty plus potential-based shaping gamma Phi(s') - Phi(s) (Ng, Harada & Russell 1999), with
Phi(s') = 0 once the episode terminated. Shaping of that form sums to Phi's end values along any
path, so no loop, weave or stall earns anything, and the best-paid behaviour is the task's own.
Phi >= 0 (see `potential`): exploration, closeness to where the evader can be, progress to
success and, optionally, coverage of the suspected disc.

Shape legend: N searchers.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from uavsearch.env import grid
from uavsearch.env.geometry import length, relative_sin_cos
from uavsearch.env.phases import disc_radius
from uavsearch.env.state import FOCUSED, SEARCH, TRACK, EnvState
from uavsearch.env.world import APPROACHES, READINGS, as_env


def search_reward(new_area, union_area, prev_union_area, params) -> jax.Array:
    """eq. 16-18: S_n / C1 + s * S_c / C2, s = +1 when S_c did not shrink."""
    sign = jnp.where(union_area >= prev_union_area, 1.0, -1.0)
    return new_area / params.c1 + sign * union_area / params.c2


def _total(x: jax.Array, on: jax.Array | None) -> jax.Array:
    """Sum of per-searcher terms [N] over the searchers `on` ([N] bool; None: all)."""
    return jnp.sum(x if on is None else jnp.where(on, x, 0.0))


def _approach(dist, prev_dist, params, on=None) -> jax.Array:
    """eq. 19/22: sum_i +-C3 / d_i, + where the distance decreased (per agent or as a team).

    With approach_reward="difference": sum_i C3 / d_i - C3 / d_i(prev), zero around any closed loop.
    With approach_reward="linear": sum_i C3 / R * (d_i(prev) - d_i) / (v_max dt), also a potential
    difference (of -d), worth C3 / R per searcher closing at full speed -- the paper's term at d = R.
    """
    params = as_env(params)
    d = jnp.maximum(dist, 1.0)
    difference = _total(params.c3 / d - params.c3 / jnp.maximum(prev_dist, 1.0), on)
    linear = params.c3 / (params.sensing_radius * params.speed_max * params.dt) * _total(prev_dist - dist, on)
    team_closer = _total(dist, on) < _total(prev_dist, on)
    sign = jnp.where(params.tracking_team, jnp.where(team_closer, 1.0, -1.0), jnp.where(dist < prev_dist, 1.0, -1.0))
    as_written = _total(sign * params.c3 / d, on)
    return jnp.select([params.approach_index == APPROACHES.index("difference"),
                       params.approach_index == APPROACHES.index("linear")], [difference, linear], as_written)  # fmt: skip


def track_reward(pos, prev_pos, heading, target, prev_target, params, on=None) -> jax.Array:
    """eq. 19-21: approach term plus sum_i C4 cos(theta_i - rho_ie).

    Args:
      pos, prev_pos: [N, 2] searchers now and one step before; heading: [N];
      target, prev_target: [2] the evader now and one step before; on: [N] bool the searchers counted (None: all).
    """
    gap = target - pos
    dist = length(gap)
    prev_dist = length(prev_target - prev_pos)
    _, cos_off = relative_sin_cos(gap, heading)  # cos(theta_i - rho_ie), without atan2
    return _approach(dist, prev_dist, params, on) + _total(params.c4 * cos_off, on)


def focused_reward(pos, prev_pos, beta, lost_time, covered_m2, covered, prev_covered, params, on=None):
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
    return _approach(dist, prev_dist, params, on) + sign * params.c5 * ratio


def warning_penalty(radar: jax.Array, params, on=None) -> jax.Array:
    """eq. 25: sum_i min(C6 (lambda_i - delta_w), 0), lambda_i the shortest return ([N, R]), over the searchers `on`."""
    shortest = jnp.min(radar, axis=-1)
    penalty = jnp.minimum(params.c6 * (shortest - params.warning_distance), 0.0)
    return _total(penalty, on)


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
    params = as_env(params)
    on = params.active  # an inactive searcher earns nothing
    search_r = search_reward(new_area, union_area, state.union_area, params)
    track_r = track_reward(pos, state.pos, heading, target_pos[0], state.target_pos[0], params, on)
    focused_r = focused_reward(pos, state.pos, phases.last_known, phases.lost_steps * params.dt, phases.suspected_m2,
                               phases.suspected_area, state.suspected_area, params, on)  # fmt: skip
    return phase_reward(phases.phase, search_r, track_r, focused_r) + warning_penalty(radar, params, on)


def estimate_distance(state: EnvState, params) -> jax.Array:
    """[N] each searcher's distance to where the evader can be: the evader itself in track, the
    suspected disc (radius v_e t_lost around beta, 0 inside it) while focused, size / 2 in search."""
    far = 0.5 * params.size
    to_evader = length(state.target_pos[0] - state.pos)
    radius = disc_radius(state.lost_steps, params)
    to_disc = jnp.maximum(length(state.last_known - state.pos) - radius, 0.0)
    d = jnp.select([state.phase == TRACK, state.phase == FOCUSED], [to_evader, to_disc], jnp.full_like(to_evader, far))
    return jnp.minimum(d, far)


def potential(state: EnvState, progress: jax.Array, params) -> jax.Array:
    """Phi(s) >= 0 of the aligned reading; progress in [0, 1] is the task's (`phases.Task.progress`).

    Phi = w_e E + w_a sum_i (1 - d_i / (size / 2)) + w_d progress [+ w_c covered share of the disc], with
    E the explored share of the free area and d_i from `estimate_distance` (so the closeness term is 0
    in search and jumps by no more than the estimate moves when the phase changes).
    """
    explored = grid.count(state.explored) / jnp.maximum(grid.count(state.free), 1)
    close = _total(1.0 - estimate_distance(state, params) / (0.5 * params.size), as_env(params).active)
    phi = params.shaping_explore * explored + params.shaping_approach * close + params.shaping_detect * progress
    radius = disc_radius(state.lost_steps, params)
    covered_m2 = state.suspected_area / params.area_per_cell * params.cell_size**2
    share = jnp.where(state.phase == FOCUSED, jnp.minimum(covered_m2 / (jnp.pi * radius**2), 1.0), 0.0)
    return phi + params.shaping_cover * share  # + 0 exactly at the default weight


def aligned_reward(state, new_state, progress, new_progress, radar, outcome, params) -> jax.Array:
    """The aligned reading's step reward: outcome + warning + g Phi(s') - Phi(s), Phi(s') = 0 once terminated
    (and at a timeout with `shaping_zero_at_timeout`).

    Args:
      state, new_state: EnvState at the step's start and end; progress, new_progress: the task's progress
      in each; radar: [N, R] returns now; outcome: (success, fell, truncated) [] bool each.
    """
    success, fell, truncated = outcome
    ended = success | fell | (truncated & params.shaping_zero_at_timeout)
    phi_next = jnp.where(ended, 0.0, potential(new_state, new_progress, params))
    shaping = params.shaping_gamma * phi_next - potential(state, progress, params)
    paid = (jnp.where(success, params.success_reward, 0.0) + jnp.where(fell, params.crash_reward, 0.0)
            + jnp.where(truncated, params.timeout_reward, 0.0))  # fmt: skip
    return (paid + shaping + warning_penalty(radar, params, as_env(params).active)).astype(jnp.float32)


class StepOutcome(NamedTuple):
    """What every reading is paid from: one step's states, what was sensed, the task stage and the outcome."""

    state: EnvState  # at the step's start
    new_state: EnvState  # at its end (before the auto-reset)
    new_area: jax.Array  # [] S_n
    union_area: jax.Array  # [] S_c
    radar: jax.Array  # [N, R] returns now
    phases: object  # the task stage's PhaseUpdate
    outcome: tuple  # (success, fell, truncated), [] bool each
    progress: tuple  # the task's progress at the start and the end, [] each


def paper_reading(s: StepOutcome, params) -> jax.Array:
    """The paper's reading: the phase's term and the warning (eq. 16-25), r_success on success, r_fall on a
    failure or a timeout."""
    new = s.new_state
    reward = team_reward(s.state, new.pos, new.heading, new.target_pos, s.new_area, s.union_area, s.phases, s.radar,
                         params)  # fmt: skip
    success, fell, truncated = s.outcome
    reward = reward + jnp.where(success, params.r_success, 0.0) + jnp.where(fell | truncated, params.r_fall, 0.0)
    return reward.astype(jnp.float32)


def aligned_reading(s: StepOutcome, params) -> jax.Array:
    """The aligned reading (`aligned_reward`)."""
    return aligned_reward(s.state, s.new_state, *s.progress, s.radar, s.outcome, params)


REWARDS = {"paper": paper_reading, "aligned": aligned_reading}  # every reading (in READINGS' order), called alike


def reward_of(s: StepOutcome, params) -> jax.Array:
    """The step's reward in the reading the world names (`world.reward_index`): every reading is computed
    and one selected, so worlds of other readings share a program. A `lax.switch` on the index, which
    computes one reading where one world steps a batch, measured no faster with the world traced
    (benchmarks/results/reward_branches.json): the readings cost little beside the grid."""
    paid = jnp.stack([REWARDS[name](s, params) for name in READINGS])
    return paid[as_env(params).reward_index]
