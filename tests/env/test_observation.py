"""The named observation layout: observations built from hand-made states, every feature read back by name."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from tests.helpers import state_with
from uavsearch.env.observation import (TEAMMATE, ObsLayout, global_layout, global_state, graph_inputs, observations,
                                       obs_size, self_layout)  # fmt: skip
from uavsearch.env.params import EnvParams
from uavsearch.env.state import FOCUSED, SEARCH, TRACK

P = EnvParams(evader="evasive", obs_time=False, obs_detection=False, obs_since_loss=False)  # §4.2.3's observation
POS = [[100.0, 200.0], [400.0, 600.0], [130.0, 240.0]]  # searcher 2 is searcher 0's nearest teammate
HEADING = [0.5, -2.0, math.pi / 2]
SPEED = [9.0, 10.0, 11.0]
RADAR = np.full((3, 16), 100.0)
RADAR[0, 3] = 40.0


def _state(**fields):
    return state_with(P, pos=POS, heading=HEADING, speed=SPEED, radar=RADAR, **fields)


def test_self_and_teammate_features_by_name():
    layout = ObsLayout.of(P)
    obs = np.asarray(observations(_state(), P))
    assert obs.shape == (3, layout.size) and layout.size == obs_size(P) == 5 + 16 + 2 * 7 + 9
    np.testing.assert_allclose(layout.read(obs, "position")[0], [2 * 100 / 1000 - 1, 2 * 200 / 1000 - 1], atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "speed")[:, 0], [-1.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "heading_sin")[:, 0], np.sin(HEADING), atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "heading_cos")[:, 0], np.cos(HEADING), atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "radar")[0, 3], 0.4, atol=1e-6)
    assert np.all(np.delete(layout.read(obs, "radar")[0], 3) == 1.0)
    # searcher 0's nearest teammate is searcher 2: 30 m east, 40 m north, 50 m away
    first = layout.read(obs, "teammate_0")[0]
    np.testing.assert_allclose(TEAMMATE.read(first, "offset"), [0.03, 0.04], atol=1e-6)
    np.testing.assert_allclose(TEAMMATE.read(first, "distance"), [0.05], atol=1e-6)
    rel = math.pi / 2 - 0.5
    np.testing.assert_allclose(TEAMMATE.read(first, "heading_sin"), [math.sin(rel)], atol=1e-6)
    np.testing.assert_allclose(TEAMMATE.read(first, "heading_cos"), [math.cos(rel)], atol=1e-6)
    bearing = math.atan2(40, 30) - 0.5
    np.testing.assert_allclose(TEAMMATE.read(first, "bearing_sin"), [math.sin(bearing)], atol=1e-6)
    np.testing.assert_allclose(TEAMMATE.read(first, "bearing_cos"), [math.cos(bearing)], atol=1e-6)
    np.testing.assert_allclose(layout.read_teammates(obs, "distance")[0, :, 0], [0.05, math.hypot(300, 400) / 1000],
                               atol=1e-6)  # fmt: skip


@pytest.mark.parametrize("phase", [SEARCH, TRACK, FOCUSED])
def test_target_block_by_phase(phase):
    layout = ObsLayout.of(P)
    evader, beta = [250.0, 200.0], [100.0, 320.0]
    obs = np.asarray(observations(_state(phase=phase, target_pos=[evader], last_known=beta, lost_steps=5), P))
    np.testing.assert_array_equal(layout.read(obs, "phase"), np.eye(3)[[phase] * 3])
    names = ("target_offset", "target_distance", "target_bearing_sin", "target_bearing_cos", "suspected_radius")
    if phase == SEARCH:
        assert all(np.all(layout.read(obs, n) == 0.0) for n in names)
        return
    where, radius = (evader, 0.0) if phase == TRACK else (beta, 12.0 * 5 / (12.0 * 30.0))
    gap = np.subtract(where, POS[0])
    np.testing.assert_allclose(layout.read(obs, "target_offset")[0], gap / 1000, atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "target_distance")[0], [np.linalg.norm(gap) / 1000], atol=1e-6)
    bearing = math.atan2(gap[1], gap[0]) - HEADING[0]
    np.testing.assert_allclose(layout.read(obs, "target_bearing_sin")[0], [math.sin(bearing)], atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "target_bearing_cos")[0], [math.cos(bearing)], atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "suspected_radius")[:, 0], [radius] * 3, atol=1e-6)


def test_global_state_and_graph_by_name():
    beta = [100.0, 320.0]
    state = _state(phase=FOCUSED, last_known=beta, lost_steps=3)
    layout, g = global_layout(P), np.asarray(global_state(state, P))
    own = self_layout(P.radar_rays)
    searchers = layout.read(g, "searchers").reshape(3, own.size)
    np.testing.assert_allclose(own.read(searchers, "speed")[:, 0], [-1.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_array_equal(layout.read(g, "phase"), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(layout.read(g, "target_position"), [-0.8, -0.36], atol=1e-6)
    assert layout.read(g, "target_known")[0] == 1.0 and "evader_position" not in layout.names
    np.testing.assert_allclose(layout.read(g, "suspected_radius"), [3 / 30], atol=1e-6)
    privileged = P.replace(privileged_critic=True)
    gp = np.asarray(global_state(state, privileged))
    np.testing.assert_allclose(global_layout(privileged).read(gp, "evader_position"), 2 * np.asarray(state.target_pos[0]) / 1000 - 1, atol=1e-6)
    graph = graph_inputs(state, P)
    np.testing.assert_allclose(own.read(np.asarray(graph.target), "position"), [-0.8, -0.36], atol=1e-6)
    assert np.all(np.asarray(graph.target)[own.slice("position").stop :] == 0.0) and bool(graph.target_mask)


def test_unknown_feature_and_bad_pack_are_named():
    with pytest.raises(ValueError, match=r"feature='altitude' is not in this layout; valid: position, speed"):
        self_layout(16).slice("altitude")
    with pytest.raises(ValueError, match=r"feature 'distance' has width 2, the layout says 1"):
        TEAMMATE.pack({n: jnp.zeros((2,)) for n in TEAMMATE.names})


def test_extras_read_back_by_name_when_on():
    assert ObsLayout.of(P).size == 44 and "time_fraction" not in global_layout(P).names
    assert ObsLayout.of(EnvParams()).size == 44 + 3  # time, detection progress and time since loss by default
    p = P.replace(obs_time=True, obs_detection=True, obs_since_loss=True, obs_evader_heading=True)
    s = state_with(p, pos=POS, heading=HEADING, speed=SPEED, radar=RADAR, t=70, detect_steps=4, lost_steps=0,
                   first_seen=60, phase=TRACK, target_heading=[0.3], target_pos=[[150.0, 250.0]])  # fmt: skip
    layout = ObsLayout.of(p)
    obs = np.asarray(observations(s, p))
    assert obs.shape == (3, 44 + 5) and np.array_equal(obs[:, :44], np.asarray(observations(s, P)))
    np.testing.assert_allclose(layout.read(obs, "time_fraction")[:, 0], [0.5] * 3, atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "detection_progress")[:, 0], [0.4] * 3, atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "time_since_loss")[:, 0], [0.0] * 3, atol=1e-6)
    np.testing.assert_allclose(layout.read(obs, "evader_heading")[0], [math.sin(0.3), math.cos(0.3)], atol=1e-6)
    g = np.asarray(global_state(s, p))
    np.testing.assert_allclose(global_layout(p).read(g, "time_fraction"), [0.5], atol=1e-6)
    # lost for 14 steps, focused: the heading is hidden, the time since the loss is 14 / 140
    lost = s._replace(phase=jnp.int32(FOCUSED), lost_steps=jnp.int32(14), detect_steps=jnp.int32(0))
    obs = np.asarray(observations(lost, p))
    np.testing.assert_allclose(layout.read(obs, "time_since_loss")[:, 0], [0.1] * 3, atol=1e-6)
    assert np.all(layout.read(obs, "evader_heading") == 0.0) and np.all(layout.read(obs, "detection_progress") == 0.0)
