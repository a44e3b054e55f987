"""Centralised soft-Q critics: the MHGAT critic of §4.3.2 (eq. 34-39), the plain MLP critic, its set form for a
family's worlds, and twins.

Shape legend: B batch, N searchers, K obstacle neighbours, O observation size, F graph node
features (= 5 + radar rays). Joint observation [B, N*O] and joint action [B, N*2].
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp

from uavsearch.env.observation import GraphObs, searchers_present, self_layout
from uavsearch.networks.dropout import HashDropout
from uavsearch.networks.gat import GAT
from uavsearch.networks.mlp import MLP

SEARCHER_O = ("position", "heading_sin", "heading_cos")  # MHGAT-O searcher node features, by name


def _batch_last(x: jax.Array, event_ndim: int) -> jax.Array:
    """[*batch, *event] -> [*event, *batch] (`event_ndim` trailing axes move to the front)."""
    b = x.ndim - event_ndim
    return jnp.transpose(x, (*range(b, x.ndim), *range(b)))


def _node_features(x: jax.Array, node_ndim: int) -> jax.Array:
    """[*batch, *nodes, F] -> [F, *nodes, *batch]: the `GAT` layout (`node_ndim` node axes)."""
    return jnp.moveaxis(_batch_last(x, node_ndim + 1), node_ndim, 0)


def obstacle_graph(graph: GraphObs, present: jax.Array | None = None) -> dict:
    """MHGAT-O's inputs (`GAT` keywords, batch axes last): each searcher attends to every searcher (or, given
    `present` [..., N], every active one) and to its own K obstacles; padded obstacles (mask False) take part
    in nothing.

    Searcher nodes are [4, N, ...] (position, heading sin and cos), the queries; obstacle nodes
    [2, N, K, ...] are (x, y), standing for (x, y, 0, 0): `GAT` counts their missing features as zero.
    """
    own = self_layout(graph.searchers.shape[-1] - self_layout(0).size)
    searchers = _node_features(graph.searchers, 1)
    searchers = jnp.concatenate([searchers[own.slice(name)] for name in SEARCHER_O])  # slices, not a gather
    obstacles = _node_features(graph.obstacles, 2)
    n = searchers.shape[1]
    mask = jnp.ones(searchers.shape[1:], bool) if present is None else _batch_last(present, 1)
    return {"nodes": searchers, "mask": mask, "queries": n,
            "own": obstacles, "own_mask": _batch_last(graph.obstacle_mask, 2)}  # fmt: skip


def target_graph(graph: GraphObs, present: jax.Array | None = None) -> dict:
    """MHGAT-T's inputs (`GAT` keywords, batch axes last): each searcher attends to every searcher (or, given
    `present` [..., N], every active one) and to the target, which is valid only while its position (the
    evader's or beta) is known.

    Nodes are [F, N + 1, ...], the N searchers (the queries) first, the target last.
    """
    nodes = _node_features(jnp.concatenate([graph.searchers, graph.target[..., None, :]], -2), 1)
    n = graph.searchers.shape[-2]
    searchers = jnp.ones(graph.target_mask.shape + (n,), bool) if present is None else present
    valid = jnp.concatenate([searchers, graph.target_mask[..., None]], -1)
    return {"nodes": nodes, "mask": _batch_last(valid, 1), "queries": n}


def _per_searcher(x: jax.Array, n: int) -> jax.Array:
    """[B, N*F] -> [B, N, F]: a joint input split by searcher."""
    return x.reshape(x.shape[:-1] + (n, x.shape[-1] // n))


def _mean_over_present(x: jax.Array, present: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(the mean of x [B, N, F] over the searchers present [B, N], the share of the N slots present [B, 1])."""
    w = present[..., None].astype(x.dtype)
    count = jnp.sum(w, -2)
    return jnp.sum(x * w, -2) / jnp.maximum(count, 1.0), count / present.shape[-1]


class GraphCritic(nn.Module):
    """q = MLP_q2(MLP_q1(O || u) || ELU(Dropout(H_O || H_T))) (eq. 38, 39).

    With `pooled`, the team is read as a set (a choice for a family's worlds, beyond the paper): MLP_q1 reads each
    searcher's o_i || u_i, its outputs and each searcher's ELU(Dropout(h_i)) are averaged over the searchers
    present, and MLP_q2 reads those means and the share of the slots present, as `SetCritic` does; so any team
    size and searcher order give the same function, and an absent searcher counts for nothing.
    """

    hidden: int = 64
    heads: int = 2
    gat_features: int = 16  # per head
    dropout: float = 0.01
    masked: bool = False  # searchers may be inactive (a family's worlds): they are no nodes, and their outputs zero
    pooled: bool = False  # MLP_q1 per searcher and MLP_q2 on the means over the searchers present

    @nn.compact
    def __call__(self, obs: jax.Array, act: jax.Array, graph: GraphObs, deterministic: bool = True) -> jax.Array:
        """obs [B, N*O], act [B, N*2], graph (batched GraphObs) -> q [B]."""
        n = graph.searchers.shape[-2]
        if self.pooled:  # eq. 38 per searcher: [B, N, H]
            o_u = MLP((self.hidden, self.hidden))((_per_searcher(obs, n), _per_searcher(act, n)))
        else:
            o_u = MLP((self.hidden, self.hidden))((obs, act))  # eq. 38; the obs part is constant for the actor
        present = searchers_present(graph.searchers) if self.masked else None  # [B, N]
        h_o = GAT(self.heads, self.gat_features, name="mhgat_o")(**obstacle_graph(graph, present))  # [H, Fo, N, B]
        h_t = GAT(self.heads, self.gat_features, name="mhgat_t")(**target_graph(graph, present))
        # the searcher nodes' outputs, in searcher order: they hold what attention drew from the obstacles
        # and the target, and do not depend on the order in which a searcher's obstacles are listed
        hf = self.heads * self.gat_features
        h = jnp.concatenate([h_o.reshape((hf,) + h_o.shape[2:]), h_t.reshape((hf,) + h_t.shape[2:])])
        h = jnp.swapaxes(h, 0, 1)  # [N, 2HFo, B]
        if present is not None:
            h = jnp.where(_batch_last(present, 1)[:, None], h, 0.0)
        h = h.reshape((-1,) + h.shape[2:])  # [N * 2HFo, B]: searcher, then H_O || H_T
        h = nn.elu(HashDropout(self.dropout, features_first=True)(h, deterministic))
        h = jnp.moveaxis(h, 0, -1)  # [B, N * 2HFo]
        if not self.pooled:
            return MLP((self.hidden,), out=1)((o_u, h))[..., 0]  # eq. 39
        present = jnp.ones(o_u.shape[:-1], bool) if present is None else present
        pooled, share = _mean_over_present(jnp.concatenate([o_u, _per_searcher(h, n)], -1), present)
        return MLP((self.hidden,), out=1)((pooled, share))[..., 0]


class MLPCritic(nn.Module):
    """q = MLP(O || u): the critic of MASAC and Ablation 2."""

    hidden: int = 64

    @nn.compact
    def __call__(self, obs: jax.Array, act: jax.Array, graph: GraphObs, deterministic: bool = True) -> jax.Array:
        """obs [B, N*O], act [B, N*2]; graph is ignored -> q [B]."""
        del graph, deterministic
        return MLP((self.hidden, self.hidden), out=1)((obs, act))[..., 0]


class SetCritic(nn.Module):
    """q = MLP(mean_i MLP(o_i || u_i) || n_present / N) over the present searchers: the MLP critic on a family's
    worlds, which reads the team as a set (any searchers present, in any order; one that is absent counts for
    nothing). Its third input is the searchers present [B, N] (None: every one), in the place of MLPCritic's unread
    graph."""

    hidden: int = 64

    @nn.compact
    def __call__(self, obs: jax.Array, act: jax.Array, present: jax.Array | None, deterministic: bool = True) -> jax.Array:
        """obs [B, N*O], act [B, N*2], present [B, N] or None -> q [B]."""
        del deterministic
        n = act.shape[-1] // 2
        if present is None:
            present = jnp.ones(act.shape[:-1] + (n,), bool)
        each = MLP((self.hidden, self.hidden))((_per_searcher(obs, n), _per_searcher(act, n)))  # [B, N, H]
        return MLP((self.hidden,), out=1)(_mean_over_present(each, present))[..., 0]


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
