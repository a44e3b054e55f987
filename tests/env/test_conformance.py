"""Conformance over every registered scenario and evader: shapes, spaces, and no NaN or inf."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.env import SCENARIOS, global_state_size, make, obs_size
from uavsearch.env.batched import random_rollout
from uavsearch.env.core import critic_inputs, reset

CASES = [(s, e) for s in SCENARIOS for e in ("random", "evasive")]


def _finite(tree):
    return all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(tree) if np.asarray(x).dtype.kind == "f")


@pytest.mark.parametrize("scenario,evader", CASES)
def test_shapes(scenario, evader):
    p = make(scenario, evader)
    obs, s = jax.jit(reset, static_argnums=1)(jax.random.PRNGKey(0), p)
    n = p.n_agents
    assert obs.shape == (n, obs_size(p)) and obs.dtype == jnp.float32
    g, graph = critic_inputs(s, p)
    assert g.shape == (global_state_size(p),)
    assert graph.searchers.shape == (n, 5 + p.radar_rays)
    assert graph.obstacles.shape == (n, p.obstacle_neighbours, 2) and graph.obstacle_mask.shape == (n, p.obstacle_neighbours)
    assert graph.target.shape == (5 + p.radar_rays,) and graph.target_mask.shape == ()
    assert s.target_pos.shape == (p.n_targets, 2) and s.obstacles.shape == (p.n_obstacles, 4)


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_no_nan_or_inf_in_10000_random_steps(scenario):
    p = make(scenario, "evasive")
    n_envs, n_steps = 50, 200

    def collect(_, out):
        obs, s, r, te, tr, info = out
        return obs, r, info["final_obs"], info["global_state"], info["graph"], s.suspected_area, s.union_area

    run = lambda key: random_rollout(key, p, n_envs, n_steps, collect)  # noqa: E731
    out = jax.jit(run)(jax.random.PRNGKey(1))
    assert np.asarray(out[1]).size == 10_000
    assert _finite(out)
