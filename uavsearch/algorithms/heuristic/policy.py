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


def _fan(starts: np.ndarray, size: float, cfg: HeuristicConfig):
    """(origin [2], rays [N, 2], ray exits [N], ring directions [N], fan offsets [N]) of the starts [N, 2], in float64."""
    starts = np.asarray(starts, dtype=np.float64)
    c0 = starts.mean(axis=0)
    centre = np.full(2, size / 2)
    toward = math.atan2(*(centre - c0)[::-1]) if np.linalg.norm(centre - c0) > 1 else math.pi / 4
    n = len(starts)
    spread = math.radians(cfg.fan_degrees)
    offsets = np.zeros(1) if n == 1 else np.linspace(-spread / 2, spread / 2, n)
    # the searcher furthest to the left of the fan axis takes the leftmost ray: paths never cross
    left = (starts - c0) @ np.array([-math.sin(toward), math.cos(toward)])
    rank = np.argsort(np.argsort(left + 1e-9 * np.arange(n)))
    angles = toward + offsets[rank]
    ring_dir = np.where(offsets[rank] >= 0, 1.0, -1.0)  # left half counter-clockwise
    rays = np.stack([np.cos(angles), np.sin(angles)], -1)
    far = size - cfg.ring_inset  # leave the ray where it crosses the far sides of the ring
    with np.errstate(divide="ignore"):
        exits = np.min(np.where(rays > 1e-9, (far - c0) / rays, np.inf), axis=-1)
    return c0, rays, exits, ring_dir, offsets[rank]


def _fan_of(params, cfg: HeuristicConfig):
    """`_fan` of a world's active searchers as float32 arrays over every slot (zeros for an inactive one):
    constants where the starts are known while tracing, else computed on the host from the traced starts
    (a callback, once per rollout: the plan is float64 numpy)."""
    n = params.n_agents

    def host(starts, active):
        active = np.asarray(active, bool)
        c0, *per_searcher = _fan(np.asarray(starts)[active], params.size, cfg)
        slots = [np.zeros((n,) + x.shape[1:], np.float32) for x in per_searcher]
        for slot, x in zip(slots, per_searcher):
            slot[active] = x
        return (np.asarray(c0, np.float32), *slots)

    active = getattr(params, "active", np.ones(n, bool))  # EnvParams: every searcher flies
    if not isinstance(params.starts, jax.core.Tracer):
        return tuple(jnp.asarray(x) for x in host(np.asarray(params.starts), np.asarray(active)))
    shapes = tuple(jax.ShapeDtypeStruct(s, jnp.float32) for s in ((2,), (n, 2), (n,), (n,), (n,)))
    return jax.pure_callback(host, shapes, params.starts, active, vmap_method="sequential")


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
    c0, rays, exits, ring_dir, offsets = _fan_of(params, cfg)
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
