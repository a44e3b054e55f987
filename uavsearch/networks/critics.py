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


def obstacle_graph(graph: GraphObs) -> dict:
    """MHGAT-O's inputs for the searcher queries (`GAT` keywords): each searcher attends to every
    searcher and to its own K obstacles; padded obstacles (mask False) take part in nothing.

    Searcher nodes are [..., N, 4] (position, heading sin and cos); obstacle nodes [..., N, K, 4]
    are (x, y, 0, 0).
    """
    searchers = graph.searchers[..., SEARCHER_O]
    obstacles = jnp.concatenate([graph.obstacles, jnp.zeros_like(graph.obstacles)], -1)
    every = jnp.ones(searchers.shape[:-1], bool)
    return {"query": searchers, "shared": searchers, "shared_mask": every,
            "own": obstacles, "own_mask": graph.obstacle_mask}  # fmt: skip


def target_graph(graph: GraphObs) -> dict:
    """MHGAT-T's inputs for the searcher queries (`GAT` keywords): each searcher attends to every
    searcher and to the target, which is valid only while its position (the evader's or beta) is known.

    Nodes are [..., N + 1, F], the target last.
    """
    n = graph.searchers.shape[-2]
    nodes = jnp.concatenate([graph.searchers, graph.target[..., None, :]], -2)
    valid = jnp.concatenate([jnp.ones(graph.target_mask.shape + (n,), bool), graph.target_mask[..., None]], -1)
    return {"query": graph.searchers, "shared": nodes, "shared_mask": valid}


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
        h_o = GAT(self.heads, self.gat_features, name="mhgat_o")(**obstacle_graph(graph))
        h_t = GAT(self.heads, self.gat_features, name="mhgat_t")(**target_graph(graph))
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
