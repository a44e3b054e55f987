"""The task stage of a step: how targets move and what the team knows of them, one pure function per task.

`task_of(params)` is the one place that reads `params.task`. A task gives:
- `move(key, state, params) -> (target_pos [T, 2], target_heading [T])`;
- `update(state, target_pos [T, 2], seen_each [T], covered [W, G], params) -> PhaseUpdate`: the
  phase fields of the next state (targets already moved) and what the reward needs of them;
- `marked(state) -> [T] bool`: the targets a rendered frame shows as found;
- `progress(state, params) -> []` in [0, 1]: how far the team is towards success (the aligned
  reward's progress potential): the detection streak over T_s, or the share of targets found.
Pursuit (S0-S4) runs the phase machine of §4.1, Figure 4: search until the evader is first
seen; track while it is inside some sensing disc; focused once it is lost, around the suspected
disc centred on its last known position beta with radius v_e (t - t_lost), until `focus_timeout`
without re-detection sends the team back to search. Static targets (S5) never leave search: a
target counts once any searcher has seen it.
Shape legend: T targets, W words per grid row, G grid rows.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp

from uavsearch.env import grid
from uavsearch.env.evader import move_evader
from uavsearch.env.state import FOCUSED, SEARCH, TRACK, EnvState


class PhaseUpdate(NamedTuple):
    """The task's fields of the next state, and the reward's inputs that come with them."""

    found: jax.Array  # [T] bool, seen at least once
    seen: jax.Array  # [] bool, a target inside some sensing disc now
    ever: jax.Array  # [] bool, seen at some step so far (this one included)
    phase: jax.Array  # [] int32
    last_known: jax.Array  # [2] beta
    lost_steps: jax.Array  # [] int32
    detect_steps: jax.Array  # [] int32
    covered_since_loss: jax.Array  # [W, G] uint32
    suspected_area: jax.Array  # [] S_s in area units (0 unless focused)
    suspected_m2: jax.Array  # [] S_s in m^2, for eq. 24's coverage ratio
    success: jax.Array  # [] bool, the task's success condition (before failures are counted)


class Task(NamedTuple):
    """A task's two stages, and what a frame marks as found."""

    move: Callable
    update: Callable
    marked: Callable  # state -> [T] bool: the targets a rendered frame fills in
    progress: Callable  # (state, params) -> [] float in [0, 1], towards the success condition


def _seen_now(state: EnvState) -> jax.Array:
    """The evader is marked while it is in view."""
    return jnp.broadcast_to(state.seen, state.found.shape)


def _found(state: EnvState) -> jax.Array:
    """A static target stays marked once found."""
    return state.found


def _move_evader(key, state: EnvState, params):
    """The evader's step (§5.2), from where it and the searchers were at the step's start."""
    p_e, h_e = move_evader(
        key, state.target_pos[0], state.target_heading[0], state.pos, state.seen, state.obstacles, params
    )
    return p_e[None], h_e[None]


def disc_radius(lost_steps: jax.Array, params) -> jax.Array:
    """The suspected disc's radius, v_e t_lost with t_lost at least one step (§4.1): the one formula the phase
    machine, the observation, the rewards and the heuristic's aim all read."""
    return params.evader_speed * jnp.maximum(lost_steps, 1) * params.dt


def pursuit(state: EnvState, target_pos: jax.Array, seen_each: jax.Array, covered: jax.Array, params) -> PhaseUpdate:
    """The phase machine of one evader (§4.1): detection streak, loss, suspected disc, timeout."""
    seen = seen_each[0]
    ever = (state.first_seen >= 0) | seen
    lost_steps = jnp.where(seen, 0, jnp.where(ever, state.lost_steps + 1, 0))
    keep_focus = (state.phase != SEARCH) & (lost_steps < params.focus_steps)
    phase = jnp.where(seen, TRACK, jnp.where(keep_focus, FOCUSED, SEARCH)).astype(jnp.int32)
    last_known = jnp.where(seen, target_pos[0], state.last_known)
    detect_steps = jnp.where(seen, state.detect_steps + 1, 0)
    since_loss = jnp.where(seen, jnp.uint32(0), state.covered_since_loss | covered)
    radius = disc_radius(lost_steps, params)
    suspect = grid.disc_bits(last_known, radius, params.grid_cells, params.cell_size) & state.free
    sus_cells = grid.count(since_loss & suspect)
    return PhaseUpdate(
        found=state.found | seen_each,
        seen=seen,
        ever=ever,
        phase=phase,
        last_known=last_known,
        lost_steps=lost_steps.astype(jnp.int32),
        detect_steps=detect_steps.astype(jnp.int32),
        covered_since_loss=since_loss,
        suspected_area=jnp.asarray(jnp.where(phase == FOCUSED, sus_cells * params.area_per_cell, 0.0), jnp.float32),
        suspected_m2=sus_cells * params.cell_size**2,
        success=detect_steps >= params.monitor_steps,
    )


def static_targets(state: EnvState, target_pos: jax.Array, seen_each: jax.Array, covered: jax.Array,
                   params) -> PhaseUpdate:
    """S5: a target counts once seen; success when all are found. The phase stays search."""
    del target_pos, covered
    found = state.found | seen_each
    return PhaseUpdate(
        found=found,
        seen=jnp.any(seen_each),
        ever=jnp.any(found),
        phase=state.phase,
        last_known=state.last_known,
        lost_steps=state.lost_steps,
        detect_steps=state.detect_steps,
        covered_since_loss=state.covered_since_loss,
        suspected_area=state.suspected_area,
        suspected_m2=jnp.float32(0.0),
        success=jnp.all(found),
    )


def _static(key, state: EnvState, params):
    """Static targets stay where they are."""
    del key, params
    return state.target_pos, state.target_heading


def _streak(state: EnvState, params) -> jax.Array:
    """Pursuit's progress: the detection streak as a share of T_s."""
    return jnp.minimum(state.detect_steps / params.monitor_steps, 1.0)


def _found_share(state: EnvState, params) -> jax.Array:
    """Static targets' progress: the share found."""
    del params
    return jnp.mean(state.found.astype(jnp.float32))


TASKS: dict[str, Task] = {"pursuit": Task(_move_evader, pursuit, _seen_now, _streak),
                          "static_targets": Task(_static, static_targets, _found, _found_share)}


def task_of(params) -> Task:
    """The task of a parameter set: the only place that reads `params.task`."""
    return TASKS[params.task]
