"""reset / step of the multi-UAV search environment: pure functions, jit- and vmap-able.

`reset(key, params) -> (obs, state)` and
`step(key, state, actions, params) -> (obs, state, reward, terminated, truncated, info)`.
`params` (EnvParams) is static; agents are the leading axis of obs [N, O] and actions [N, 2]
(physical units of Table 1: a_v in m/s^2, a_theta in rad/s; clipped to the bounds).
`step` auto-resets a finished episode and keeps its true last observation in
`info["final_obs"]` (with `final_global_state`, `final_graph`); `step_env` does not reset.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch import rng
from uavsearch.env import grid
from uavsearch.env.dynamics import move_searchers
from uavsearch.env.evader import move_evader, spawn
from uavsearch.env.geometry import inside_area, inside_rects, length, radar
from uavsearch.env.observation import global_state, graph_inputs, observations
from uavsearch.env.obstacles import layout
from uavsearch.env.reward import focused_reward, phase_reward, search_reward, track_reward, warning_penalty
from uavsearch.env.state import FOCUSED, SEARCH, TRACK, EnvState


def _coverage(pos: jax.Array, free: jax.Array, params) -> jax.Array:
    """Free cells inside the union of all sensing discs ([W, G])."""
    return grid.discs_union(pos, params.sensing_radius, params.grid_cells, params.cell_size) & free


def _start_pose(params):
    """(positions [N, 2], headings [N], speeds [N]) of the searchers at the start."""
    n = params.n_agents
    return (
        jnp.asarray(params.starts, dtype=jnp.float32),
        jnp.full((n,), params.start_heading, jnp.float32),
        jnp.full((n,), params.start_speed, jnp.float32),
    )


def _layout_and_start(key: jax.Array, params):
    """(obstacles, free cells, radar, initial coverage) at the start of an episode."""
    obstacles = layout(key, params)
    free = grid.free_bits(obstacles, params.grid_cells, params.cell_size)
    pos, heading, _ = _start_pose(params)
    return obstacles, free, radar(pos, heading, obstacles, params), _coverage(pos, free, params)


def reset(key: jax.Array, params) -> tuple[jax.Array, EnvState]:
    """Start an episode: fixed searcher starts, a fresh evader (and obstacles for S3)."""
    k_obstacles, k_targets = rng.split(key)
    t = params.n_targets
    if params.random_obstacles is None:  # fixed layout: evaluate once, while tracing
        with jax.ensure_compile_time_eval():
            obstacles, free, radar0, covered = _layout_and_start(k_obstacles, params)
    else:
        obstacles, free, radar0, covered = _layout_and_start(k_obstacles, params)
    targets, target_heading = spawn(k_targets, obstacles, params)
    zeros = jnp.zeros_like(free)
    pos, heading, speed = _start_pose(params)
    state = EnvState(
        pos=pos,
        heading=heading,
        speed=speed,
        radar=radar0,
        target_pos=targets,
        target_heading=target_heading,
        found=jnp.zeros((t,), bool),
        obstacles=obstacles,
        free=free,
        explored=covered,
        in_view=covered,
        visits=grid.add_visits((zeros,) * params.visit_count_bits, covered),
        covered_since_loss=zeros,
        union_area=grid.count(covered) * params.area_per_cell,
        suspected_area=jnp.float32(0.0),
        phase=jnp.int32(SEARCH),
        seen=jnp.array(False),
        last_known=jnp.zeros(2),
        lost_steps=jnp.int32(0),
        detect_steps=jnp.int32(0),
        t=jnp.int32(0),
        first_seen=jnp.int32(-1),
        lost_total=jnp.int32(0),
        losses=jnp.int32(0),
        ret=jnp.float32(0.0),
    )
    return observations(state, params), state


def _failures(pos: jax.Array, obstacles: jax.Array, params):
    """(collision, departure) flags after the searchers moved."""
    collided = jnp.array(False)
    if obstacles.shape[0] > 0:
        collided = jnp.any(inside_rects(pos, obstacles))
    n = params.n_agents
    # keep this a reduction (norm), not geometry.length: XLA then materialises the new positions
    # once instead of fusing their computation into every cell of the coverage-grid kernels
    # (measured: 2.5x slower steps with the elementwise form; benchmarks/env_throughput.py)
    dist = jnp.linalg.norm(pos[:, None] - pos[None], axis=-1) + jnp.eye(n) * 1e9
    collided = collided | jnp.any(dist < params.safe_distance)
    departed = ~jnp.all(inside_area(pos, params.size))
    return collided, departed


def step_env(key: jax.Array, state: EnvState, actions: jax.Array, params):
    """Advance one step without resetting. Returns (obs, state, reward, terminated, truncated, info)."""
    pos, heading, speed = move_searchers(state.pos, state.heading, state.speed, actions, params)
    if params.task == "pursuit":
        p_e, h_e = move_evader(
            key, state.target_pos[0], state.target_heading[0], state.pos, state.seen, state.obstacles, params
        )
        target_pos, target_heading = p_e[None], h_e[None]
    else:
        target_pos, target_heading = state.target_pos, state.target_heading
    collided, departed = _failures(pos, state.obstacles, params)
    radar_now = radar(pos, heading, state.obstacles, params)

    # coverage (eq. 16-17): newly explored S_n and union S_c, in cells of the free area
    covered = _coverage(pos, state.free, params)
    new_area = grid.count(covered & ~state.explored) * params.area_per_cell
    union_area = grid.count(covered) * params.area_per_cell
    search_r = search_reward(new_area, union_area, state.union_area, params)

    # detection, shared instantly by all searchers (§3.1)
    seen_each = jnp.any(length(target_pos[:, None] - pos[None]) <= params.sensing_radius, axis=1)
    t_now = state.t + 1
    if params.task == "pursuit":
        seen = seen_each[0]
        found = state.found | seen_each
        ever = (state.first_seen >= 0) | seen
        lost_steps = jnp.where(seen, 0, jnp.where(ever, state.lost_steps + 1, 0))
        keep_focus = (state.phase != SEARCH) & (lost_steps < params.focus_steps)
        phase = jnp.where(seen, TRACK, jnp.where(keep_focus, FOCUSED, SEARCH)).astype(jnp.int32)
        last_known = jnp.where(seen, target_pos[0], state.last_known)
        detect_steps = jnp.where(seen, state.detect_steps + 1, 0)
        success = detect_steps >= params.monitor_steps
        since_loss = jnp.where(seen, jnp.uint32(0), state.covered_since_loss | covered)
        radius = params.evader_speed * jnp.maximum(lost_steps, 1) * params.dt
        suspect = grid.disc_bits(last_known, radius, params.grid_cells, params.cell_size) & state.free
        sus_cells = grid.count(since_loss & suspect)
        suspected_area = jnp.where(phase == FOCUSED, sus_cells * params.area_per_cell, 0.0)
        track_r = track_reward(pos, state.pos, heading, target_pos[0], state.target_pos[0], params)
        focused_r = focused_reward(
            pos, state.pos, last_known, lost_steps * params.dt,
            sus_cells * params.cell_size**2, suspected_area, state.suspected_area, params,
        )  # fmt: skip
        reward = phase_reward(phase, search_r, track_r, focused_r)
    else:  # S5: static targets, a target counts once any searcher has seen it
        found = state.found | seen_each
        seen, ever = jnp.any(seen_each), jnp.any(found)
        lost_steps, phase, last_known = state.lost_steps, state.phase, state.last_known
        detect_steps, since_loss, suspected_area = state.detect_steps, state.covered_since_loss, state.suspected_area
        success = jnp.all(found)
        reward = search_r
    reward = reward + warning_penalty(radar_now, params)  # eq. 25

    fell = collided | departed
    success = success & ~fell
    terminated = fell | success
    truncated = (t_now >= params.max_steps) & ~terminated
    reward = reward + jnp.where(success, params.r_success, 0.0) + jnp.where(fell | truncated, params.r_fall, 0.0)
    reward = reward.astype(jnp.float32)

    new_state = EnvState(
        pos=pos,
        heading=heading,
        speed=speed,
        radar=radar_now,
        target_pos=target_pos,
        target_heading=target_heading,
        found=found,
        obstacles=state.obstacles,
        free=state.free,
        explored=state.explored | covered,
        in_view=covered,
        visits=grid.add_visits(state.visits, covered & ~state.in_view),
        covered_since_loss=since_loss,
        union_area=union_area,
        suspected_area=jnp.asarray(suspected_area, jnp.float32),
        phase=phase,
        seen=seen,
        last_known=last_known,
        lost_steps=lost_steps.astype(jnp.int32),
        detect_steps=detect_steps.astype(jnp.int32),
        t=t_now,
        first_seen=jnp.where((state.first_seen < 0) & seen, t_now, state.first_seen),
        lost_total=state.lost_total + (ever & ~seen).astype(jnp.int32),
        losses=state.losses + (state.seen & ~seen).astype(jnp.int32),
        ret=state.ret + reward,
    )
    info = {
        "success": success,
        "collision": collided,
        "departure": departed,
        "global_state": global_state(new_state, params),
        "graph": graph_inputs(new_state, params),
    }
    return observations(new_state, params), new_state, reward, terminated, truncated, info


def step(key: jax.Array, state: EnvState, actions: jax.Array, params):
    """Advance one step and auto-reset a finished episode, keeping its true last observation in info."""
    k_step, k_reset = rng.split(key)
    obs, new_state, reward, terminated, truncated, info = step_env(k_step, state, actions, params)
    done = terminated | truncated
    _, state_reset = reset(k_reset, params)
    info = dict(info, final_obs=obs, final_global_state=info["global_state"], final_graph=info["graph"],
                final_state=new_state)  # fmt: skip
    state_out = jax.tree.map(lambda r, s: jnp.where(done, r, s), state_reset, new_state)
    info["global_state"] = global_state(state_out, params)
    info["graph"] = graph_inputs(state_out, params)
    return observations(state_out, params), state_out, reward, terminated, truncated, info


def critic_inputs(state: EnvState, params):
    """(global_state [S], graph GraphObs) of a state, e.g. right after `reset`."""
    return global_state(state, params), graph_inputs(state, params)
