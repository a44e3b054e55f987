"""Centralised soft-Q critics: the MHGAT critic of §4.3.2 (eq. 34-39), the plain MLP critic, and twins.

Shape legend: B batch, N searchers, K obstacle neighbours, O observation size, F graph node
features (= 5 + radar rays). Joint observation [B, N*O] and joint action [B, N*2].
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.env.observation import GraphObs
from uavsearch.networks.dropout import HashDropout
from uavsearch.networks.gat import GAT
from uavsearch.networks.mlp import MLP

SEARCHER_O = np.array([0, 1, 3, 4])  # MHGAT-O searcher node: position and heading (sin, cos)


def obstacle_graph(graph: GraphObs) -> tuple[jax.Array, jax.Array]:
    """MHGAT-O nodes (N searchers, then each searcher's K obstacles) and adjacency.

    A searcher attends to every searcher and to its own K obstacles; an obstacle to itself and
    its searcher; padded obstacles (mask False) take part in nothing.
    Returns features [..., N + N*K, 4] and adjacency [..., J, J].
    """
    n, k = graph.obstacle_mask.shape[-2:]
    searchers = graph.searchers[..., SEARCHER_O]
    obstacles = jnp.concatenate([graph.obstacles, jnp.zeros_like(graph.obstacles)], -1)
    feats = jnp.concatenate([searchers, obstacles.reshape(obstacles.shape[:-3] + (n * k, 4))], -2)
    owner = np.concatenate([np.arange(n), np.repeat(np.arange(n), k)])  # searcher each node belongs to
    is_searcher = np.arange(n + n * k) < n
    structure = (is_searcher[:, None] & is_searcher[None, :]) | (owner[:, None] == owner[None, :])
    structure &= is_searcher[:, None] | is_searcher[None, :] | np.eye(n + n * k, dtype=bool)
    valid = jnp.concatenate([jnp.ones(graph.obstacle_mask.shape[:-2] + (n,), bool),
                             graph.obstacle_mask.reshape(graph.obstacle_mask.shape[:-2] + (n * k,))], -1)  # fmt: skip
    return feats, structure & valid[..., :, None] & valid[..., None, :]


def target_graph(graph: GraphObs) -> tuple[jax.Array, jax.Array]:
    """MHGAT-T nodes (N searchers, then the target) and adjacency: all-to-all among valid nodes.

    Returns features [..., N + 1, F] and adjacency [..., N + 1, N + 1]; the target is valid only
    while its position (the evader's or beta) is known.
    """
    n = graph.searchers.shape[-2]
    feats = jnp.concatenate([graph.searchers, graph.target[..., None, :]], -2)
    valid = jnp.concatenate([jnp.ones(graph.target_mask.shape + (n,), bool), graph.target_mask[..., None]], -1)
    return feats, valid[..., :, None] & valid[..., None, :]


class GraphCritic(nn.Module):
    """q = MLP_q2(MLP_q1(O || u) || ELU(Dropout(H_O || H_T))) (eq. 38, 39)."""

    hidden: int = 64
    heads: int = 2
    gat_features: int = 16  # per head
    dropout: float = 0.01

    @nn.compact
    def __call__(self, obs: jax.Array, act: jax.Array, graph: GraphObs, deterministic: bool = True) -> jax.Array:
        """obs [B, N*O], act [B, N*2], graph (batched GraphObs) -> q [B]."""
        o_u = MLP((self.hidden, self.hidden))(jnp.concatenate([obs, act], -1))  # eq. 38
        n = graph.searchers.shape[-2]
        h_o = GAT(self.heads, self.gat_features, name="mhgat_o")(*obstacle_graph(graph), queries=n)
        h_t = GAT(self.heads, self.gat_features, name="mhgat_t")(*target_graph(graph), queries=n)
        # the searcher nodes' outputs, in searcher order: they hold what attention drew from the obstacles
        # and the target, and do not depend on the order in which a searcher's obstacles are listed
        h = jnp.concatenate([h_o, h_t], -1).reshape(h_o.shape[:-2] + (-1,))
        h = nn.elu(HashDropout(self.dropout)(h, deterministic))
        return MLP((self.hidden,), out=1)(jnp.concatenate([o_u, h], -1))[..., 0]  # eq. 39


class MLPCritic(nn.Module):
    """q = MLP(O || u): the critic of MASAC and Ablation 2."""

    hidden: int = 64

    @nn.compact
    def __call__(self, obs: jax.Array, act: jax.Array, graph: GraphObs, deterministic: bool = True) -> jax.Array:
        """obs [B, N*O], act [B, N*2]; graph is ignored -> q [B]."""
        del graph, deterministic
        return MLP((self.hidden, self.hidden), out=1)(jnp.concatenate([obs, act], -1))[..., 0]


class Twin(nn.Module):
    """Two independent copies of a critic evaluated in one fused call: q [2, B]."""

    critic: nn.Module

    @nn.compact
    def __call__(self, obs, act, graph, deterministic: bool = True) -> jax.Array:
        """Both critics on the same inputs."""
        twin = nn.vmap(
            lambda mdl, o, a, g, d: mdl(o, a, g, d),
            variable_axes={"params": 0},
            split_rngs={"params": True, "dropout": True},
            in_axes=(None, None, None, None),
            axis_size=2,
        )
        return twin(self.critic, obs, act, graph, deterministic)
