"""Phase transitions on a scripted episode: the evader is placed by hand before every step."""

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.env.params import EnvParams
from uavsearch.env.state import FOCUSED, SEARCH, TRACK
from tests.helpers import STEP_ENV, state_with

P = EnvParams(evader="random")  # no obstacles; zero actions keep the searchers on the diagonal
FAR = np.array([900.0, 100.0])  # > 500 m from every searcher position of the script


def _run(script):
    """Step with zero actions; before step k put the evader near searcher 0 ('near') or FAR.

    Returns the list of states after each step.
    """
    state = state_with(P, target_pos=[FAR])
    out = []
    for k, where in enumerate(script):
        ahead = np.asarray(state.pos[0]) + 10.0 * np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
        spot = ahead + [50.0, 0.0] if where == "near" else FAR  # the evader then moves 12 m
        state = state._replace(target_pos=jnp.asarray([spot], jnp.float32))
        _, state, _, term, trunc, _ = STEP_ENV(jax.random.PRNGKey(k), state, jnp.zeros((3, 2)), P)
        assert not bool(term | trunc)
        out.append(state)
    return out


def test_search_track_focused_track_then_timeout_to_search():
    script = ["far", "far", "near", "near", "far", "far", "near", "far"] + ["far"] * 30
    states = _run(script)
    phases = [int(s.phase) for s in states]
    assert phases[:2] == [SEARCH, SEARCH]
    assert phases[2:4] == [TRACK, TRACK]
    assert phases[4:6] == [FOCUSED, FOCUSED]
    assert phases[6] == TRACK
    # lost again at step 8 (index 7): focused while fewer than 30 s have passed since the loss
    lost = [int(s.lost_steps) for s in states[7:]]
    assert lost == list(range(1, 32))
    assert all(p == FOCUSED for p in phases[7 : 7 + 29])  # lost 1..29 s
    assert phases[7 + 29] == SEARCH and phases[-1] == SEARCH  # 30 s without re-detection
    # beta is the evader's position at its last sighting (after that step's move)
    np.testing.assert_allclose(np.asarray(states[-1].last_known), np.asarray(states[6].target_pos[0]))
    # bookkeeping for the metrics: first seen at step 3, two losses, 2 + 31 unseen steps since
    s = states[-1]
    assert int(s.first_seen) == 3 and int(s.losses) == 2 and int(s.lost_total) == 2 + 31


def test_suspected_area_grows_from_the_loss():
    states = _run(["near", "far", "far", "far"])
    areas = [float(s.suspected_area) for s in states[1:]]
    assert int(states[1].phase) == FOCUSED
    assert areas[0] > 0 and areas == sorted(areas)
    # S_s never exceeds the suspected disc itself (radius 12 t_lost, in cells of 100 m^2)
    for t, a in enumerate(areas, start=1):
        assert a <= np.pi * (12.0 * t + 10) ** 2 / 100.0
