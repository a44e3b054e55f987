"""The masked multi-head GAT and the MHGAT critic: attention weights, masks, permutation invariance, empty rows."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.env.core import reset
from uavsearch.env.observation import graph_inputs
from uavsearch.networks.critics import GraphCritic, obstacle_graph
from uavsearch.networks.gat import GAT

J, FI = 7, 5


def _inputs(seed: int):
    """Random node features and a random adjacency with self-loops."""
    k1, k2 = jax.random.split(jax.random.PRNGKey(seed))
    h = jax.random.normal(k1, (4, J, FI))
    adj = (jax.random.uniform(k2, (4, J, J)) < 0.5) | jnp.eye(J, dtype=bool)
    return h, adj


@pytest.mark.parametrize("seed", range(3))
def test_attention_rows_sum_to_one_and_masked_nodes_get_zero(seed):
    h, adj = _inputs(seed)
    gat = GAT(heads=2, features=3)
    params = gat.init(jax.random.PRNGKey(1), h, adj)
    _, attn = gat.apply(params, h, adj, return_attention=True)  # [4, H, J, J]
    np.testing.assert_allclose(np.asarray(attn.sum(-1)), 1.0, atol=1e-6)
    assert float(jnp.max(jnp.where(adj[:, None], 0.0, attn))) == 0.0


def test_output_is_the_attention_weighted_sum_of_projected_neighbours():
    """Recompute eq. 35-37 in numpy for one graph and head, from the layer's own parameters."""
    h, adj = _inputs(5)
    gat = GAT(heads=2, features=3)
    p = gat.init(jax.random.PRNGKey(2), h, adj)
    out = np.asarray(gat.apply(p, h, adj))
    w = np.asarray(p["params"]["W"]["kernel"])  # [FI, H, F]
    a_src, a_dst = np.asarray(p["params"]["a_src"]), np.asarray(p["params"]["a_dst"])
    x, m = np.asarray(h[0]), np.asarray(adj[0])
    for head in range(2):
        wh = x @ w[:, head, :]  # [J, F]
        e = (wh @ a_src[head])[:, None] + (wh @ a_dst[head])[None, :]
        e = np.where(e > 0, e, 0.2 * e)
        e = np.where(m, np.exp(e - e.max()), 0.0)
        att = e / e.sum(-1, keepdims=True)
        np.testing.assert_allclose(out[0, :, head * 3 : (head + 1) * 3], att @ wh, rtol=1e-4, atol=1e-5)


def test_all_masked_row_gives_finite_output_and_gradients():
    h, adj = _inputs(0)
    adj = adj.at[:, 2, :].set(False)  # node 2 attends to nothing (not even itself)
    gat = GAT(heads=2, features=3)
    p = gat.init(jax.random.PRNGKey(1), h, adj)
    out = gat.apply(p, h, adj)
    assert bool(jnp.all(jnp.isfinite(out))) and float(jnp.abs(out[:, 2]).max()) == 0.0
    g = jax.grad(lambda p: jnp.sum(gat.apply(p, h, adj) ** 2))(p)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves(g))
    adj_none = jnp.zeros_like(adj)
    g = jax.grad(lambda p: jnp.sum(gat.apply(p, h, adj_none) ** 2))(p)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves(g))


def _critic_batch(s0, n_batch=3):
    """Joint obs/actions and graph inputs of a few reset states of S0."""
    keys = jax.random.split(jax.random.PRNGKey(0), n_batch)
    obs, states = jax.vmap(lambda k: reset(k, s0))(keys)
    graph = jax.vmap(lambda s: graph_inputs(s, s0))(states)
    # put a known target in the middle of the batch so MHGAT-T has a live node
    graph = graph._replace(target_mask=graph.target_mask.at[1].set(True), target=graph.target.at[1, :2].set(0.3))
    act = jax.random.uniform(jax.random.PRNGKey(1), (n_batch, obs.shape[1] * 2), minval=-1, maxval=1)
    return obs.reshape(n_batch, -1), act, graph


def test_critic_is_invariant_to_the_order_of_a_searchers_obstacles(s0):
    obs, act, graph = _critic_batch(s0)
    critic = GraphCritic(gat_features=4)
    p = critic.init(jax.random.PRNGKey(3), obs, act, graph)
    q = critic.apply(p, obs, act, graph)
    perm = jnp.array([2, 0, 1])
    shuffled = graph._replace(obstacles=graph.obstacles[:, :, perm], obstacle_mask=graph.obstacle_mask[:, :, perm])
    np.testing.assert_allclose(critic.apply(p, obs, act, shuffled), q, rtol=1e-5, atol=1e-5)
    # and the obstacles matter at all: moving one changes q
    moved = graph._replace(obstacles=graph.obstacles.at[:, 0, 0].add(0.5))
    assert float(jnp.max(jnp.abs(critic.apply(p, obs, act, moved) - q))) > 1e-6


def test_padded_obstacles_are_ignored(s0):
    obs, act, graph = _critic_batch(s0)
    critic = GraphCritic(gat_features=4)
    masked = graph._replace(obstacle_mask=graph.obstacle_mask.at[:, :, 2].set(False))
    p = critic.init(jax.random.PRNGKey(3), obs, act, masked)
    q = critic.apply(p, obs, act, masked)
    moved = masked._replace(obstacles=masked.obstacles.at[:, :, 2].add(0.7))
    np.testing.assert_allclose(critic.apply(p, obs, act, moved), q, rtol=1e-6, atol=1e-6)
    _, adj = obstacle_graph(masked)
    n, k = 3, 3
    padded_nodes = n + np.arange(n) * k + 2
    assert not bool(jnp.any(adj[:, :, padded_nodes])) and not bool(jnp.any(adj[:, padded_nodes, :]))


def test_unknown_target_is_ignored(s0):
    obs, act, graph = _critic_batch(s0)
    critic = GraphCritic(gat_features=4)
    p = critic.init(jax.random.PRNGKey(3), obs, act, graph)
    q = critic.apply(p, obs, act, graph)
    moved = graph._replace(target=graph.target.at[:, :2].add(0.4))
    dq = np.abs(np.asarray(critic.apply(p, obs, act, moved) - q))
    assert dq[0] < 1e-6 and dq[2] < 1e-6 and dq[1] > 1e-6  # only the batch entry whose target is known moves


def test_query_rows_equal_the_full_layers_first_rows():
    h, adj = _inputs(3)
    gat = GAT(heads=2, features=3)
    p = gat.init(jax.random.PRNGKey(4), h, adj)
    np.testing.assert_allclose(gat.apply(p, h, adj, queries=3), gat.apply(p, h, adj)[:, :3], rtol=1e-6, atol=1e-6)
