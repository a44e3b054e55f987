"""Conformance over every registered scenario and evader: shapes, spaces, and no NaN or inf."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.env import SCENARIOS, global_state_size, make, obs_size
from uavsearch.env.core import critic_inputs, reset, step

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
    bound = jnp.array([p.accel_max, p.turn_rate_max])
    n_envs, n_steps = 50, 200

    def run(key):
        _, s = jax.vmap(reset, in_axes=(0, None))(jax.random.split(key, n_envs), p)

        def body(s, k):
            k_a, k_s = jax.random.split(k)
            a = jax.random.uniform(k_a, (n_envs, p.n_agents, 2), minval=-1.0, maxval=1.0) * bound
            obs, s, r, te, tr, info = jax.vmap(step, in_axes=(0, 0, 0, None))(jax.random.split(k_s, n_envs), s, a, p)
            keep = (obs, r, info["final_obs"], info["global_state"], info["graph"], s.suspected_area, s.union_area)
            return s, keep

        return jax.lax.scan(body, s, jax.random.split(key, n_steps))[1]

    out = jax.jit(run)(jax.random.PRNGKey(1))
    assert np.asarray(out[1]).size == 10_000
    assert _finite(out)
