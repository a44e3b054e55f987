"""Local observations (§4.2.3), the critic's global state (eq. 14) and the graph inputs of MHGAT.

Shape legend: N searchers, J observed teammates, K obstacle neighbours, R radar rays,
O observation size, S global-state size, F graph node features (= 5 + R).
All entries are normalised to about [-1, 1]: positions 2p/L - 1, offsets and distances / L,
speed (v - v_mid) / v_half, angles as (sin, cos), radar eta = lambda / lambda_max in [0, 1].
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from uavsearch.env.geometry import length, rect_distance, relative_sin_cos
from uavsearch.env.state import FOCUSED, SEARCH, TRACK, EnvState

SELF_BASE = 5  # position (2), speed, sin/cos heading (2) before the R radar ratios
TEAMMATE_SIZE = 7  # offset (2), distance, sin/cos relative heading, sin/cos relative bearing
TARGET_SIZE = 9  # phase one-hot (3), offset (2), distance, sin/cos bearing, suspected radius


class GraphObs(NamedTuple):
    """Node inputs of the graph-attention critic (MHGAT-O and MHGAT-T)."""

    searchers: jax.Array  # [N, F] position, sin/cos heading, speed, eta
    obstacles: jax.Array  # [N, K, 2] centres of each searcher's K nearest obstacles
    obstacle_mask: jax.Array  # [N, K] bool, False for padding when M < K
    target: jax.Array  # [F] known evader position (track) or beta (focused), zero-padded
    target_mask: jax.Array  # [] bool, False in the search phase


def obs_size(params) -> int:
    """O, the length of one searcher's observation."""
    return SELF_BASE + params.radar_rays + TEAMMATE_SIZE * params.n_teammates + TARGET_SIZE


def global_state_size(params) -> int:
    """S, the length of the critic's global state."""
    extra = 2 if params.privileged_critic else 0
    return params.n_agents * (SELF_BASE + params.radar_rays) + 7 + extra


def _self_features(state: EnvState, params) -> jax.Array:
    """[N, 5 + R] position, speed, heading and radar of every searcher."""
    mid = 0.5 * (params.speed_min + params.speed_max)
    half = 0.5 * (params.speed_max - params.speed_min)
    return jnp.concatenate(
        [
            2.0 * state.pos / params.size - 1.0,
            ((state.speed - mid) / half)[:, None],
            jnp.sin(state.heading)[:, None],
            jnp.cos(state.heading)[:, None],
            state.radar / params.radar_range,
        ],
        axis=-1,
    )


def known_target(state: EnvState, params):
    """(position [2], known []) of what the team knows: the evader in track, beta in focused."""
    if params.task == "static_targets":
        return jnp.zeros(2), jnp.array(False)
    pos = jnp.where(state.phase == TRACK, state.target_pos[0], state.last_known)
    return pos, state.phase != SEARCH


def suspected_radius(state: EnvState, params) -> jax.Array:
    """Radius of the suspected disc, v_e * t_lost, while focused; 0 otherwise."""
    lost_time = jnp.maximum(state.lost_steps * params.dt, params.dt)
    return jnp.where(state.phase == FOCUSED, params.evader_speed * lost_time, 0.0)


def _teammates(state: EnvState, params) -> jax.Array:
    """[N, J * 7] features of each searcher's J nearest teammates."""
    n, j = params.n_agents, params.n_teammates
    if j == 0:
        return jnp.zeros((n, 0))
    gap = state.pos[None, :, :] - state.pos[:, None, :]  # [N, N, 2] from i to k
    dist = length(gap)
    _, order = jax.lax.top_k(-jnp.where(jnp.eye(n, dtype=bool), jnp.inf, dist), j)  # [N, J] nearest
    g = jnp.take_along_axis(gap, order[..., None], axis=1)  # [N, J, 2]
    d = jnp.take_along_axis(dist, order, axis=1)
    c, s = jnp.cos(state.heading), jnp.sin(state.heading)
    sin_head = s[order] * c[:, None] - c[order] * s[:, None]  # sin(theta_k - theta_i)
    cos_head = c[order] * c[:, None] + s[order] * s[:, None]
    sin_bear, cos_bear = relative_sin_cos(g, state.heading[:, None])
    feats = jnp.concatenate(
        [
            g / params.size,
            (d / params.size)[..., None],
            sin_head[..., None],
            cos_head[..., None],
            sin_bear[..., None],
            cos_bear[..., None],
        ],
        axis=-1,
    )
    return feats.reshape(n, j * TEAMMATE_SIZE)


def _target_block(state: EnvState, params) -> jax.Array:
    """[N, 9] phase one-hot and what the team knows of the evader, zeros in search."""
    pos, known = known_target(state, params)
    gap = pos - state.pos
    dist = length(gap)
    sin_bear, cos_bear = relative_sin_cos(gap, state.heading)
    radius = suspected_radius(state, params) / (params.evader_speed * params.focus_timeout)
    info = jnp.concatenate(
        [
            gap / params.size,
            (dist / params.size)[:, None],
            sin_bear[:, None],
            cos_bear[:, None],
            jnp.broadcast_to(radius, (params.n_agents, 1)),
        ],
        axis=-1,
    )
    onehot = jax.nn.one_hot(state.phase, 3)
    return jnp.concatenate(
        [jnp.broadcast_to(onehot, (params.n_agents, 3)), jnp.where(known, info, 0.0)], axis=-1
    )


def observations(state: EnvState, params) -> jax.Array:
    """[N, O] local observation of every searcher."""
    return jnp.concatenate(
        [_self_features(state, params), _teammates(state, params), _target_block(state, params)],
        axis=-1,
    )


def global_state(state: EnvState, params) -> jax.Array:
    """[S] centralised critic input: every searcher's state plus the shared target information."""
    pos, known = known_target(state, params)
    radius = suspected_radius(state, params) / (params.evader_speed * params.focus_timeout)
    parts = [
        _self_features(state, params).reshape(-1),
        jax.nn.one_hot(state.phase, 3),
        jnp.where(known, 2.0 * pos / params.size - 1.0, 0.0),
        known.astype(jnp.float32)[None],
        radius[None],
    ]
    if params.privileged_critic:
        parts.append(2.0 * state.target_pos[0] / params.size - 1.0)
    return jnp.concatenate(parts)


def graph_inputs(state: EnvState, params) -> GraphObs:
    """Node features for MHGAT-O (searchers + K nearest obstacles) and MHGAT-T (+ target)."""
    n, k, m = params.n_agents, params.obstacle_neighbours, state.obstacles.shape[0]
    feats = _self_features(state, params)
    if m > 0:
        dist = rect_distance(state.pos, state.obstacles)  # [N, M]
        kk = min(k, m)
        _, idx = jax.lax.top_k(-dist, kk)
        centres = 0.5 * (state.obstacles[:, :2] + state.obstacles[:, 2:])
        near = 2.0 * centres[idx] / params.size - 1.0  # [N, kk, 2]
        near = jnp.concatenate([near, jnp.zeros((n, k - kk, 2))], axis=1)
        mask = jnp.arange(k) < kk
    else:
        near, mask = jnp.zeros((n, k, 2)), jnp.zeros((k,), bool)
    pos, known = known_target(state, params)
    target = jnp.zeros(feats.shape[-1]).at[:2].set(jnp.where(known, 2.0 * pos / params.size - 1.0, 0.0))
    return GraphObs(feats, near, jnp.broadcast_to(mask, (n, k)), target, known)


class ObsLayout(NamedTuple):
    """Where each block of an observation lives; used by hand-written controllers and tests."""

    radar: slice
    teammates: slice
    target: slice

    @staticmethod
    def of(params) -> "ObsLayout":
        """The layout for a parameter set."""
        r = SELF_BASE + params.radar_rays
        t = r + TEAMMATE_SIZE * params.n_teammates
        return ObsLayout(slice(SELF_BASE, r), slice(r, t), slice(t, t + TARGET_SIZE))
