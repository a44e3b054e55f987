"""reset / step of the multi-UAV search environment: pure functions, jit- and vmap-able.

`reset(key, params) -> (obs, state)` and
`step(key, state, actions, params) -> (obs, state, reward, terminated, truncated, info)`.
`params` is an Env (a static spec and a traced world, env/world.py) or EnvParams (bound in their own
spec); agents are the leading axis of obs [N, O] and actions [N, 2] (physical units of Table 1: a_v in
m/s^2, a_theta in rad/s; clipped to the bounds).
`step` auto-resets a finished episode and keeps its true last observation in
`info["final_obs"]` (with `final_global_state`, `final_graph`); `step_env` does not reset.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from uavsearch import rng
from uavsearch.env import grid
from uavsearch.env.dynamics import move_searchers
from uavsearch.env.evader import spawn
from uavsearch.env.geometry import inside_area, inside_rects, length, radar
from uavsearch.env.observation import global_state, graph_inputs, observations
from uavsearch.env.obstacles import sample_rects
from uavsearch.env.phases import task_of
from uavsearch.env.reward import StepOutcome, reward_of
from uavsearch.env.state import SEARCH, EnvState
from uavsearch.env.world import Env, as_env


def _coverage(pos: jax.Array, free: jax.Array, params) -> jax.Array:
    """Free cells inside the union of all sensing discs ([W, G])."""
    return grid.discs_union(pos, params.sensing_radius, params.grid_cells, params.cell_size) & free


def _area(cells: jax.Array, params) -> jax.Array:
    """[] float32 area of a cell mask in `params.area_unit`, as a strong type: a weak-typed state leaf
    would come back from a checkpoint strong, and the resumed run loop would compile again."""
    return jnp.asarray(grid.count(cells) * params.area_per_cell, jnp.float32)


def _start_pose(params):
    """(positions [N, 2], headings [N], speeds [N]) of the searchers at the start."""
    n = params.n_agents
    return (
        jnp.asarray(params.starts, dtype=jnp.float32),
        jnp.full((n,), params.start_heading, jnp.float32),
        jnp.full((n,), params.start_speed, jnp.float32),
    )


def _layout_and_start(obstacles: jax.Array, params):
    """(free cells, radar, initial coverage) of a layout at the start of an episode."""
    free = grid.free_bits(obstacles, params.grid_cells, params.cell_size)
    pos, heading, _ = _start_pose(params)
    return free, radar(pos, heading, obstacles, params), _coverage(pos, free, params)


def fixed_layout_start(env: Env):
    """(free cells, radar, initial coverage) of a world's own obstacles (`world.bind` stores them)."""
    return _layout_and_start(env.obstacles, env)


def _episode_layout(key: jax.Array, params: Env):
    """(obstacles, free cells, radar, initial coverage) of an episode: the world's, or drawn now (S3)."""
    w = params.world
    stored = (w.obstacles, w.free, w.start_radar, w.start_covered)
    if not params.spec.random_layout:  # static: no world of this spec draws its obstacles
        return stored

    def drawn():
        obstacles = sample_rects(key, params)
        return (obstacles, *_layout_and_start(obstacles, params))

    return jax.lax.cond(w.draws_layout, drawn, lambda: stored)


def _initial_state(key: jax.Array, params: Env) -> EnvState:
    """The state at t = 0: searchers at their starts, fresh targets (and obstacles for S3), nothing seen."""
    k_obstacles, k_targets = rng.split(key)
    obstacles, free, radar0, covered = _episode_layout(k_obstacles, params)
    targets, target_heading = spawn(k_targets, obstacles, params)
    zeros = jnp.zeros_like(free)
    pos, heading, speed = _start_pose(params)
    return EnvState(
        pos=pos, heading=heading, speed=speed, radar=radar0,
        target_pos=targets, target_heading=target_heading, found=jnp.zeros((params.n_targets,), bool),
        obstacles=obstacles, free=free, explored=covered, in_view=covered,
        visits=grid.add_visits((zeros,) * params.visit_count_bits, covered), covered_since_loss=zeros,
        union_area=_area(covered, params), suspected_area=jnp.float32(0.0),
        phase=jnp.int32(SEARCH), seen=jnp.array(False), last_known=jnp.zeros(2),
        lost_steps=jnp.int32(0), detect_steps=jnp.int32(0), t=jnp.int32(0), first_seen=jnp.int32(-1),
        lost_total=jnp.int32(0), losses=jnp.int32(0), ret=jnp.float32(0.0),
    )  # fmt: skip


def reset(key: jax.Array, params) -> tuple[jax.Array, EnvState]:
    """Start an episode: fixed searcher starts, a fresh evader (and obstacles for S3). params: Env or EnvParams."""
    params = as_env(params)
    state = _initial_state(key, params)
    return observations(state, params), state


def _failures(pos: jax.Array, obstacles: jax.Array, params):
    """(collision, departure) flags of the active searchers after they moved."""
    active = params.active
    collided = jnp.array(False)
    if obstacles.shape[0] > 0:
        collided = jnp.any(inside_rects(pos, obstacles) & active[:, None])
    n = params.n_agents
    # keep this a reduction (norm), not geometry.length: XLA then materialises the new positions
    # once instead of fusing their computation into every cell of the coverage-grid kernels
    # (the elementwise form makes steps much slower; benchmarks/env_throughput.py shows it)
    dist = jnp.linalg.norm(pos[:, None] - pos[None], axis=-1) + jnp.eye(n) * 1e9
    collided = collided | jnp.any((dist < params.safe_distance) & active[:, None] & active[None])
    departed = ~jnp.all(inside_area(pos, params.size) | ~active)
    return collided, departed


def _outcome(success, collided, departed, t_now, params):
    """(success, fell, terminated, truncated) of a step: success needs no failure; a timeout truncates."""
    fell = collided | departed
    success = success & ~fell
    terminated = fell | success
    truncated = (t_now >= params.max_steps) & ~terminated
    return success, fell, terminated, truncated


class Sensed(NamedTuple):
    """What the searchers sense after moving: failures, radar, coverage (eq. 16-17), detection (§3.1)."""

    collided: jax.Array  # [] bool
    departed: jax.Array  # [] bool
    radar: jax.Array  # [N, R] m
    covered: jax.Array  # [W, G] free cells inside some sensing disc now
    new_area: jax.Array  # [] S_n, in area units
    union_area: jax.Array  # [] S_c, in area units
    seen_each: jax.Array  # [T] bool, each target inside some searcher's disc (shared instantly)


def _sense(state: EnvState, pos: jax.Array, heading: jax.Array, target_pos: jax.Array, params) -> Sensed:
    """The sense stage, from the searchers' and targets' new positions."""
    collided, departed = _failures(pos, state.obstacles, params)
    covered = _coverage(pos, state.free, params)
    return Sensed(
        collided=collided,
        departed=departed,
        radar=radar(pos, heading, state.obstacles, params),
        covered=covered,
        new_area=grid.count(covered & ~state.explored) * params.area_per_cell,
        union_area=_area(covered, params),
        seen_each=jnp.any(length(target_pos[:, None] - pos[None]) <= params.sensing_radius, axis=1),
    )


def step_env(key: jax.Array, state: EnvState, actions: jax.Array, params):
    """Advance one step without resetting. Returns (obs, state, reward, terminated, truncated, info).

    A pipeline: move (searchers, then the task's targets) -> sense -> phase (the task stage,
    env/phases.py) -> outcome -> reward (env/reward.py, in the reading the world names).
    """
    params = as_env(params)
    task = task_of(params)
    pos, heading, speed = move_searchers(state.pos, state.heading, state.speed, actions, params)
    moves = params.active  # an inactive searcher stays where it is parked
    pos = jnp.where(moves[:, None], pos, state.pos)
    heading, speed = jnp.where(moves, heading, state.heading), jnp.where(moves, speed, state.speed)
    target_pos, target_heading = task.move(key, state, params)
    sensed = _sense(state, pos, heading, target_pos, params)
    ph = task.update(state, target_pos, sensed.seen_each, sensed.covered, params)
    t_now = state.t + 1
    success, fell, terminated, truncated = _outcome(ph.success, sensed.collided, sensed.departed, t_now, params)
    new_state = state._replace(
        pos=pos, heading=heading, speed=speed, radar=sensed.radar, target_pos=target_pos,
        target_heading=target_heading, found=ph.found, explored=state.explored | sensed.covered,
        in_view=sensed.covered, visits=grid.add_visits(state.visits, sensed.covered & ~state.in_view),
        covered_since_loss=ph.covered_since_loss, union_area=sensed.union_area, suspected_area=ph.suspected_area,
        phase=ph.phase, seen=ph.seen, last_known=ph.last_known, lost_steps=ph.lost_steps,
        detect_steps=ph.detect_steps, t=t_now, first_seen=jnp.where((state.first_seen < 0) & ph.seen, t_now, state.first_seen),
        lost_total=state.lost_total + (ph.ever & ~ph.seen).astype(jnp.int32),
        losses=state.losses + (state.seen & ~ph.seen).astype(jnp.int32),
    )  # fmt: skip
    reward = reward_of(StepOutcome(state, new_state, sensed.new_area, sensed.union_area, sensed.radar, ph,
                                   (success, fell, truncated), (task.progress(state, params),
                                                                task.progress(new_state, params))), params)  # fmt: skip
    new_state = new_state._replace(ret=state.ret + reward)
    info = {"success": success, "collision": sensed.collided, "departure": sensed.departed,
            "global_state": global_state(new_state, params), "graph": graph_inputs(new_state, params)}  # fmt: skip
    return observations(new_state, params), new_state, reward, terminated, truncated, info


def step(key: jax.Array, state: EnvState, actions: jax.Array, params):
    """Advance one step and auto-reset a finished episode, keeping its true last observation in info.

    The observation, global state and graph after a reset are each picked between those of the reset
    state and those of the step's end: those computed from the picked state, within one float32 ulp, but
    a reset state's are nearly free under vmap (all but the fresh evader is the world's, one value for the
    whole batch), and the step's end's are needed for `final_obs` anyway (benchmarks/step_outputs.py).
    A world of a fixed layout keeps its obstacles and free cells through the reset: a state must be stepped
    in the world it was reset in (`algorithms.common.trainer.pooled_step` resets in a new world itself).
    """
    params = as_env(params)
    k_step, k_reset = rng.split(key)
    obs, new_state, reward, terminated, truncated, info = step_env(k_step, state, actions, params)
    done = terminated | truncated
    obs_reset, state_reset = reset(k_reset, params)
    if not params.spec.random_layout:
        # a fixed layout: the state holds the world's obstacles and free cells already, so they are not picked
        # (the same values either way; picking the free-cell grid cost about 6% of a vmapped step:
        # benchmarks/results/world_throughput_fixed_layout.json)
        state_reset = state_reset._replace(obstacles=new_state.obstacles, free=new_state.free)

    def pick(fresh, ended):
        return jax.tree.map(lambda r, s: jnp.where(done, r, s), fresh, ended)

    out = with_final(obs, new_state, info)
    fresh = critic_inputs(state_reset, params)
    out["global_state"], out["graph"] = pick(fresh, (info["global_state"], info["graph"]))
    return pick(obs_reset, obs), pick(state_reset, new_state), reward, terminated, truncated, out


def with_final(obs: jax.Array, state: EnvState, info: dict) -> dict:
    """`step_env`'s info with the step's end kept under final_* (obs, global state, graph, state), as `step`
    returns it before an auto-reset replaces the rest."""
    return dict(info, final_obs=obs, final_global_state=info["global_state"], final_graph=info["graph"],
                final_state=state)


def critic_inputs(state: EnvState, params):
    """(global_state [S], graph GraphObs) of a state, e.g. right after `reset`."""
    params = as_env(params)
    return global_state(state, params), graph_inputs(state, params)
