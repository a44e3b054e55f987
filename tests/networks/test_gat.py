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

Q, S, K, FI, B = 3, 4, 2, 5, 4  # the queries are the first Q of the S shared nodes


def _inputs(seed: int):
    """Random shared and own node features (batch last) with random masks (every query keeps a neighbour)."""
    k1, k3, k4, k5 = jax.random.split(jax.random.PRNGKey(seed), 4)
    nodes = jax.random.normal(k1, (FI, S, B))
    own = jax.random.normal(k3, (FI, Q, K, B))
    mask = (jax.random.uniform(k4, (S, B)) < 0.6).at[0].set(True)
    own_mask = jax.random.uniform(k5, (Q, K, B)) < 0.5
    return {"nodes": nodes, "mask": mask, "queries": Q, "own": own, "own_mask": own_mask}


def _full_mask(x):
    """[Q, S + K, B]: which neighbour each query attends to."""
    return jnp.concatenate([jnp.broadcast_to(x["mask"][None], (Q, S, B)), x["own_mask"]], 1)


@pytest.mark.parametrize("seed", range(3))
def test_attention_rows_sum_to_one_and_masked_nodes_get_zero(seed):
    x = _inputs(seed)
    gat = GAT(heads=2, features=3)
    params = gat.init(jax.random.PRNGKey(1), **x)
    _, attn = gat.apply(params, **x, return_attention=True)  # [H, Q, S + K, B]
    np.testing.assert_allclose(np.asarray(attn.sum(2)), 1.0, atol=1e-6)
    assert float(jnp.max(jnp.where(_full_mask(x)[None], 0.0, attn))) == 0.0


@pytest.mark.parametrize("with_own", [True, False])
def test_output_is_the_attention_weighted_sum_of_projected_neighbours(with_own):
    """Recompute eq. 35-37 in numpy for each graph, query and head, from the layer's own parameters."""
    x = _inputs(5)
    if not with_own:
        x = {k: x[k] for k in ("nodes", "mask", "queries")}
    gat = GAT(heads=2, features=3)
    p = gat.init(jax.random.PRNGKey(2), **x)
    out = np.asarray(gat.apply(p, **x))  # [H, F, Q, B]
    assert out.shape == (2, 3, Q, B)
    w = np.asarray(p["params"]["W"]["kernel"])  # [FI, H, F]
    a_src, a_dst = np.asarray(p["params"]["a_src"]), np.asarray(p["params"]["a_dst"])
    nodes = np.asarray(x["nodes"])
    for b in range(B):
        for i in range(Q):
            nbr, m = nodes[:, :, b].T, np.asarray(x["mask"][:, b])  # [S, FI], [S]
            if with_own:
                nbr = np.concatenate([nbr, np.asarray(x["own"][:, i, :, b]).T])
                m = np.concatenate([m, np.asarray(x["own_mask"][i, :, b])])
            for head in range(2):
                wh = nbr @ w[:, head, :]  # [S (+ K), F]
                e = nodes[:, i, b] @ w[:, head, :] @ a_src[head] + wh @ a_dst[head]
                e = np.where(e > 0, e, 0.2 * e)
                e = np.where(m, np.exp(e - e.max()), 0.0)
                np.testing.assert_allclose(out[head, :, i, b], (e / e.sum()) @ wh, rtol=1e-4, atol=1e-5)


def test_all_masked_row_gives_finite_output_and_gradients():
    x = _inputs(0)
    x["mask"] = x["mask"].at[:, 1].set(False)
    x["own_mask"] = x["own_mask"].at[..., 1].set(False)  # batch entry 1: no query attends to anything
    gat = GAT(heads=2, features=3)
    p = gat.init(jax.random.PRNGKey(1), **x)
    out = gat.apply(p, **x)
    assert bool(jnp.all(jnp.isfinite(out))) and float(jnp.abs(out[..., 1]).max()) == 0.0
    g = jax.grad(lambda p: jnp.sum(gat.apply(p, **x) ** 2))(p)
    assert all(bool(jnp.all(jnp.isfinite(v))) for v in jax.tree.leaves(g))
    none = {**x, "mask": jnp.zeros_like(x["mask"]), "own_mask": jnp.zeros_like(x["own_mask"])}
    g = jax.grad(lambda p: jnp.sum(gat.apply(p, **none) ** 2))(p)
    assert all(bool(jnp.all(jnp.isfinite(v))) for v in jax.tree.leaves(g))


def _critic_batch(s0, n_batch=3):
    """Joint obs/actions and graph inputs of a few reset states of S0."""
    keys = jax.random.split(jax.random.PRNGKey(0), n_batch)
    # jitted: one compilation, not one per operation
    obs, states = jax.jit(jax.vmap(lambda k: reset(k, s0)))(keys)
    graph = jax.jit(jax.vmap(lambda s: graph_inputs(s, s0)))(states)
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
    assert not bool(jnp.any(obstacle_graph(masked)["own_mask"][:, 2]))  # [N, K, B]


def test_obstacle_graph_links_each_searcher_to_every_searcher_and_its_own_obstacles(s0):
    _, _, graph = _critic_batch(s0)
    g = obstacle_graph(graph)  # batch last
    n, k = graph.obstacle_mask.shape[-2:]
    assert g["queries"] == n and g["nodes"].shape[1] == n and bool(jnp.all(g["mask"]))
    # position (x, y) and heading (sin, cos): features 0, 1, 3, 4 of the self block (tests/env/test_observation.py)
    np.testing.assert_array_equal(g["nodes"], np.moveaxis(np.asarray(graph.searchers)[..., [0, 1, 3, 4]], (0, 2), (2, 0)))
    # searcher i's own K obstacles, (x, y): their heading features are zero and left out
    np.testing.assert_array_equal(np.moveaxis(np.asarray(g["own"]), -1, 0), np.moveaxis(np.asarray(graph.obstacles), -1, 1))
    assert g["own"].shape[:3] == (2, n, k)


def test_own_nodes_with_fewer_features_count_the_missing_ones_as_zero():
    x = _inputs(7)
    short = {**x, "own": x["own"][:2]}
    padded = {**x, "own": jnp.concatenate([x["own"][:2], jnp.zeros_like(x["own"][2:])])}
    gat = GAT(heads=2, features=3)
    p = gat.init(jax.random.PRNGKey(4), **padded)
    np.testing.assert_allclose(gat.apply(p, **short), gat.apply(p, **padded), rtol=1e-6, atol=1e-6)
    assert float(jnp.max(jnp.abs(gat.apply(p, **short) - gat.apply(p, **x)))) > 1e-3  # the features matter


def test_unknown_target_is_ignored(s0):
    obs, act, graph = _critic_batch(s0)
    critic = GraphCritic(gat_features=4)
    p = critic.init(jax.random.PRNGKey(3), obs, act, graph)
    q = critic.apply(p, obs, act, graph)
    moved = graph._replace(target=graph.target.at[:, :2].add(0.4))
    dq = np.abs(np.asarray(critic.apply(p, obs, act, moved) - q))
    assert dq[0] < 1e-6 and dq[2] < 1e-6 and dq[1] > 1e-6  # only the batch entry whose target is known moves
