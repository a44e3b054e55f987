"""A hand-written team controller that uses only the searchers' local observations (no learning).

Search: the searchers fan out from their start along rays spread over `fan_degrees` towards the
area's centre (a moving barrier of sensing discs), then patrol a square ring inset from the
boundary, half the team each way. Track: pure pursuit of the evader; the searchers that are not
the evader's nearest lead it along its likely escape line (away from the nearest searcher).
Focused: each searcher heads for a point on the suspected disc's rim, in a cone of directions
around the escape line (from the team centre through beta). Always: radar-based obstacle and
boundary avoidance (the clear ray nearest to the wanted heading) and teammate repulsion.
Shape legend: N searchers, J teammates, R radar rays.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.policy import Policy
from uavsearch.env.geometry import wrap_angle
from uavsearch.env.observation import ObsLayout
from uavsearch.env.state import FOCUSED, TRACK


@dataclasses.dataclass(frozen=True)
class HeuristicConfig:
    """Constants of the heuristic planner (metres, degrees)."""

    fan_degrees: float = 70.0  # spread of the fan-out rays
    ring_inset: float = 150.0  # patrol ring distance from the boundary
    lookahead: float = 60.0  # pure-pursuit lookahead on rays and the ring
    lead: float = 0.5  # fraction of the distance led ahead of a fleeing evader
    focus_cone_degrees: float = 70.0  # spread of the focused-search aim points
    clearance: float = 45.0  # radar return below which a ray counts as blocked
    teammate_radius: float = 40.0  # teammates closer than this repel


def _fan(params, cfg: HeuristicConfig):
    """(origin [2], rays [N, 2], ray exits [N], ring directions [N], fan offsets [N]) of a world's active
    searchers' starts as float32, zeros in an inactive searcher's slot; computed in the program (a world's
    starts may be traced), in float64 as numpy would (`jax.enable_x64` for these few operations alone).

    The rays spread over `fan_degrees` around the line from the starts' centre towards the area's; the
    searcher furthest to the left of that line takes the leftmost ray, so paths never cross. In the program
    rather than a host callback: XLA never keeps a program with a callback in its persistent cache, so every
    heuristic rollout compiled anew in every process; in float64 because the episodes of the evasive evader
    part ways over a last-bit change of the plan (float32 moved one of 8 recorded S0 episodes' outcomes)."""
    n, size = params.n_agents, float(params.size)
    active = jnp.asarray(getattr(params, "active", np.ones(n, bool)), bool)  # EnvParams: every searcher flies
    with jax.enable_x64(True):
        f64 = jnp.float64
        starts = jnp.asarray(params.starts).astype(f64)
        k = jnp.sum(active.astype(f64))
        c0 = jnp.sum(jnp.where(active[:, None], starts, 0.0), 0) / k
        gap = size / 2 - c0
        toward = jnp.where(jnp.sqrt(jnp.sum(gap * gap)) > 1, jnp.arctan2(gap[1], gap[0]), math.pi / 4)
        spread = math.radians(cfg.fan_degrees)
        d = starts - c0
        index = jnp.cumsum(active) - 1  # a searcher's place among the active ones
        left = d[:, 0] * -jnp.sin(toward) + d[:, 1] * jnp.cos(toward) + 1e-9 * index.astype(f64)
        rank = jnp.sum((left[None, :] < left[:, None]) & active[None, :], 1)  # ties: the 1e-9 steps part them
        step = spread / jnp.maximum(k - 1, 1)  # np.linspace: start + j * step, the last one exactly the end
        offsets = jnp.where(k > 1, jnp.where(rank == k - 1, spread / 2, rank.astype(f64) * step - spread / 2), 0.0)
        angles = toward + offsets
        rays = jnp.stack([jnp.cos(angles), jnp.sin(angles)], -1)
        far = size - cfg.ring_inset  # leave the ray where it crosses the far sides of the ring
        ahead = rays > 1e-9
        exits = jnp.min(jnp.where(ahead, (far - c0) / jnp.where(ahead, rays, 1.0), jnp.inf), -1)
        ring_dir = jnp.where(offsets >= 0, 1.0, -1.0)  # left half counter-clockwise
        plan = [x.astype(jnp.float32) for x in (c0, rays, exits, ring_dir, offsets)]
    here = lambda x: jnp.where(active.reshape((n,) + (1,) * (x.ndim - 1)), x, 0.0)  # noqa: E731
    return plan[0], *(here(x) for x in plan[1:])


def _ring_target(pos: jax.Array, direction: jax.Array, size: float, cfg: HeuristicConfig):
    """Pure-pursuit point on the square patrol ring, `lookahead` ahead in `direction` (+1 = ccw)."""
    d = cfg.ring_inset
    side = size - 2 * d
    corners = jnp.array([[d, d], [size - d, d], [size - d, size - d], [d, size - d]])
    edges = jnp.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    t = jnp.clip(jnp.einsum("nkc,kc->nk", pos[:, None] - corners, edges), 0.0, side)  # [N, 4]
    foot = corners + t[..., None] * edges
    k = jnp.argmin(jnp.sum((pos[:, None] - foot) ** 2, -1), axis=-1)
    s = (k * side + jnp.take_along_axis(t, k[:, None], 1)[:, 0] + direction * cfg.lookahead) % (4 * side)
    seg = jnp.floor(s / side).astype(jnp.int32) % 4
    return corners[seg] + (s - seg * side)[:, None] * edges[seg]


def _unit(v: jax.Array) -> jax.Array:
    """Vectors scaled to length 1 (zero stays zero)."""
    return v / jnp.maximum(jnp.linalg.norm(v, axis=-1, keepdims=True), 1e-6)


def _rot(v: jax.Array, a: jax.Array) -> jax.Array:
    """Rotate [N, 2] vectors by angles [N]."""
    c, s = jnp.cos(a), jnp.sin(a)
    return jnp.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], -1)


def _avoid(want: jax.Array, heading: jax.Array, radar: jax.Array, cfg: HeuristicConfig) -> jax.Array:
    """Steer within the clear arc around the nose that a turn can reach without crossing a blocked ray.

    Rays are swept from the nose to each side until the first blocked one; the wanted heading is
    clipped into that arc (half a ray inside its edges). If the nose itself is blocked, turn
    towards the more open side.
    """
    n_rays = radar.shape[-1]
    step = 2 * jnp.pi / n_rays
    half = n_rays // 2
    clear = radar >= cfg.clearance  # [N, R]
    left = jnp.cumprod(clear[:, : half + 1], axis=-1)  # rays 0, 1, ..., R/2 (counter-clockwise)
    right = jnp.cumprod(jnp.concatenate([clear[:, :1], clear[:, ::-1][:, : half]], -1), axis=-1)  # 0, R-1, ...
    left_edge = (jnp.sum(left, -1) - 1.5) * step  # last reachable clear ray, half a ray inside
    right_edge = (jnp.sum(right, -1) - 1.5) * step
    all_clear = jnp.all(clear, -1)
    rel = wrap_angle(want - heading)
    inside = jnp.clip(rel, -jnp.maximum(right_edge, 0.0), jnp.maximum(left_edge, 0.0))
    open_left = jnp.sum(radar[:, 1:half], -1) >= jnp.sum(radar[:, half + 1 :], -1)
    blocked = jnp.where(open_left, jnp.pi, -jnp.pi)  # full turn towards the open side
    rel = jnp.where(all_clear, rel, jnp.where(clear[:, 0], inside, blocked))
    return heading + rel


def make_heuristic(params, cfg: HeuristicConfig = HeuristicConfig()) -> Policy:
    """Build the heuristic team policy for a scenario (EnvParams, or an Env whose world may be traced).
    The carry is each searcher's search mode."""
    n, size = params.n_agents, params.size
    layout = ObsLayout.of(params)
    c0, rays, exits, ring_dir, offsets = _fan(params, cfg)
    cone = offsets * cfg.focus_cone_degrees / max(cfg.fan_degrees, 1e-9)
    focus_max = params.evader_speed * params.focus_timeout
    half = cfg.teammate_radius

    def act(key, obs, ring_mode):
        del key
        pos = (layout.read(obs, "position") + 1.0) * size / 2
        heading = jnp.arctan2(layout.read(obs, "heading_sin")[:, 0], layout.read(obs, "heading_cos")[:, 0])
        radar = layout.read(obs, "radar") * params.radar_range
        phase = jnp.argmax(layout.read(obs, "phase")[0])
        gap = layout.read(obs, "target_offset") * size  # world-frame offset to the evader (track) or beta (focused)
        mates = layout.read_teammates(obs, "offset") * size  # [N, J, 2]
        present = layout.read_teammates(obs, "distance")[..., 0] > 0  # [N, J]: a zero block is no teammate

        # search: ray until the ring's far side, then the ring
        proj = jnp.sum((pos - c0) * rays, -1)
        ring_mode = ring_mode | (proj >= exits)
        q_ray = c0 + jnp.maximum(proj + cfg.lookahead, cfg.lookahead)[:, None] * rays
        q_search = jnp.where(ring_mode[:, None], _ring_target(pos, ring_dir, size, cfg), q_ray)

        # track: the evader's nearest searcher pursues, the others lead along the escape line
        target = pos + gap
        team = jnp.concatenate([jnp.zeros((n, 1, 2)), mates], 1)  # [N, 1 + J, 2] me first, then teammates
        in_team = jnp.concatenate([jnp.ones((n, 1), bool), present], 1)
        nearest = jnp.argmin(jnp.where(in_team, jnp.linalg.norm(gap[:, None] - team, axis=-1), jnp.inf), -1)  # the evader's
        nearest_pos = pos + jnp.take_along_axis(team, nearest[:, None, None], 1)[:, 0]
        flee = _unit(target - nearest_pos)
        lead = cfg.lead * jnp.linalg.norm(gap, axis=-1, keepdims=True) * flee
        q_track = jnp.where((nearest == 0)[:, None], target, target + lead)

        # focused: rim points of the suspected disc, in a cone around the escape line
        radius = layout.read(obs, "suspected_radius")[:, 0] * focus_max
        centre = jnp.sum(team, 1) / jnp.sum(in_team, 1, keepdims=True)  # absent blocks are zeros
        q_focus = target + radius[:, None] * _rot(_unit(target - (pos + centre)), cone)

        q = jnp.select([phase == TRACK, phase == FOCUSED], [q_track, q_focus], q_search)
        q = jnp.clip(q, 60.0, size - 60.0)
        want_vec = _unit(q - pos)
        if mates.shape[1]:
            dm = jnp.linalg.norm(mates, axis=-1, keepdims=True)
            push = jnp.sum(-mates / jnp.maximum(dm, 1e-6) * jnp.clip((half - dm) / half, 0.0, 1.0), 1)
            want_vec = want_vec + 2.0 * push
        want = jnp.arctan2(want_vec[:, 1], want_vec[:, 0])
        want = _avoid(want, heading, radar, cfg)
        turn = jnp.clip(wrap_angle(want - heading) / params.dt, -params.turn_rate_max, params.turn_rate_max)
        actions = jnp.stack([jnp.full((n,), params.accel_max), turn], -1)
        return actions, ring_mode

    return Policy(init=lambda key: jnp.zeros((n,), bool), act=act)
