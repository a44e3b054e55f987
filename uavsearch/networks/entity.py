"""The entity torso: one searcher's observation as tokens, its own token attending to its teammates'.

The observation (`env/observation.py`, `ObsLayout`) is split by name: the searcher's own features (its self
block, the target block and the team-wide extras: everything not about a teammate or an obstacle) make one
token, each of the J teammate blocks makes one, and with `obs_obstacles` = K each of the K nearest obstacles'
blocks one more (embedded by their own layer, then keys beside the teammates'). The own token queries the teammate tokens with multi-head attention; a
teammate block of zeros (no teammate there) is masked out, so the output is the same for any order of the
teammate blocks and for any J, and one set of weights flies any team size. The output is the torso's
features, on which the actor's heads sit (`networks/actors.py`). It reads the observation as the
environment gives it (features about [-1, 1], absent teammates as zero blocks); each token is layer-normed.
Hand-written: one attention query per searcher is a few lines (flax's MultiHeadDotProductAttention
would add a length-1 query axis and its own masks' broadcasting for the same product).

The key and value projections are linear, so they are moved to the query's side, which is one token
where the teammates are J: q . (K t + b) = (K^T q) . t + q . b, whose last term is the same for every
teammate and so leaves the softmax as it is; and sum_j a_j (V t_j + c) = V (sum_j a_j t_j) + c sum_j a_j.
The function and its parameters (named and shaped as `nn.Dense` layers "key" and "value") are those of
projecting every teammate token, at a J-th of those products' cost (`benchmarks/entity_torso.py`).

Shape legend: J teammate blocks, W token width, H heads.
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp

from uavsearch.env.observation import OBSTACLE, TARGET, TEAMMATE, extras_layout, self_layout
from uavsearch.networks.mlp import MLP, DenseParams


def masked_softmax(logits: jax.Array, present: jax.Array) -> jax.Array:
    """Softmax over the last axis among the entries where `present` holds, zeros elsewhere and everywhere when
    none is present; shifted by the largest present logit, so that very negative logits do not underflow."""
    logits = jnp.where(present, logits, -jnp.inf)
    top = jnp.max(logits, -1, keepdims=True, initial=-jnp.inf)
    top = jax.lax.stop_gradient(jnp.where(jnp.isfinite(top), top, 0.0))
    e = jnp.exp(logits - top)
    return e / jnp.maximum(jnp.sum(e, -1, keepdims=True), 1e-30)


class EntityTorso(nn.Module):
    """Own token attending to teammate tokens, then an MLP on both: obs [..., O] -> features [..., hidden]."""

    radar_rays: int  # R: the self block is 5 + R wide
    tail: int  # the width after the teammate blocks: the target block and the extras (not the obstacle blocks)
    obstacles: int = 0  # K obstacle blocks at the end (`obs_obstacles`): K more tokens, embedded apart
    hidden: int = 64
    layers: int = 2
    heads: int = 4

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:
        own_width, k_width = self_layout(self.radar_rays).size, self.obstacles * OBSTACLE.size
        body = obs[..., : obs.shape[-1] - k_width]  # everything but the obstacle blocks
        j = (body.shape[-1] - own_width - self.tail) // TEAMMATE.size
        mates = body[..., own_width : own_width + j * TEAMMATE.size].reshape(obs.shape[:-1] + (j, TEAMMATE.size))
        own = jnp.concatenate([body[..., :own_width], body[..., own_width + j * TEAMMATE.size :]], -1)
        present = jnp.any(mates != 0.0, -1)  # [..., J]
        w, h = self.hidden, self.heads
        me = nn.LayerNorm(name="own_norm")(nn.relu(nn.Dense(w, name="own_embed")(own)))  # [..., W]
        them = nn.LayerNorm(name="mate_norm")(nn.relu(nn.Dense(w, name="mate_embed")(mates)))  # [..., J, W]
        if self.obstacles:  # obstacle tokens join the teammates' as keys, with their own embedding
            blocks = obs[..., obs.shape[-1] - k_width :].reshape(obs.shape[:-1] + (self.obstacles, OBSTACLE.size))
            walls = nn.LayerNorm(name="obstacle_norm")(nn.relu(nn.Dense(w, name="obstacle_embed")(blocks)))
            them = jnp.concatenate([them, walls], -2)  # [..., J + K, W]
            present = jnp.concatenate([present, jnp.any(blocks != 0.0, -1)], -1)
        d = w // h
        q = nn.Dense(w, name="query")(me).reshape(me.shape[:-1] + (h, d))
        k_kernel, _ = DenseParams(w, name="key")(w)  # its bias adds the same logit to every teammate: no effect
        v_kernel, v_bias = DenseParams(w, name="value")(w)
        q_in = jnp.einsum("...hd,whd->...hw", q, k_kernel.reshape(w, h, d))  # K^T q, [..., H, W]
        logits = jnp.einsum("...hw,...jw->...hj", q_in, them) / jnp.sqrt(d)
        weights = masked_softmax(logits, present[..., None, :])  # [..., H, J]; no teammate: all zero
        mixed = jnp.einsum("...hj,...jw->...hw", weights, them)  # sum_j a_j t_j per head
        pooled = jnp.einsum("...hw,whd->...hd", mixed, v_kernel.reshape(w, h, d))
        pooled = pooled + v_bias.reshape(h, d) * jnp.sum(weights, -1, keepdims=True)
        return MLP((self.hidden,) * self.layers)((me, pooled.reshape(me.shape)))


def entity_torso(params, hidden: int) -> EntityTorso:
    """The entity torso for the observations of `params` (an Env, EnvParams or spec)."""
    return EntityTorso(params.radar_rays, TARGET.size + extras_layout(params).size, params.obs_obstacles, hidden=hidden)
