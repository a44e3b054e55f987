"""A masked multi-head graph attention layer on neighbour lists (§4.3.2, eq. 35-37), batch axes last.

Shape legend: Fi input features, S shared nodes, Q queries, K own neighbours per query, H heads,
Fo output features per head, `...` the batch axes. Written by hand: the graphs have at most a
dozen nodes. Rather than a dense [J, J] adjacency, each query's neighbours are the nodes every
query sees (MHGAT-O: the searchers; MHGAT-T: the searchers and the target) and, optionally, a
padded list of its own (MHGAT-O: the searcher's K obstacles), each with a mask. That is the same
attention over the same neighbours, with no work on pairs that can never attend to each other.
The queries are the first Q shared nodes (the searchers): the MHGAT critic only needs their outputs.

Arrays are feature- and node-major with the batch axes last: on the CPU every elementwise op and
every reduction over neighbours, heads or features then runs along the batch, the one long axis,
instead of along axes of 2 to 16; with the critic's first layers on their input parts
(`networks/mlp.py`) that makes NGASAC's update faster than a batch-first layout
(`python benchmarks/update_latency.py` times it).
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp


def masked_softmax(logits: jax.Array, mask: jax.Array, axis: int = -1) -> jax.Array:
    """Softmax over `axis` restricted to `mask`; an all-masked row gives zeros (not NaN)."""
    logits = jnp.where(mask, logits, -1e9)
    e = jnp.exp(logits - jax.lax.stop_gradient(jnp.max(logits, axis, keepdims=True))) * mask
    return e / jnp.maximum(jnp.sum(e, axis, keepdims=True), 1e-20)


class _Projection(nn.Module):
    """The kernel [Fi, H, Fo] of an `nn.DenseGeneral` from Fi to (H, Fo) (same name, shape, initial values)."""

    heads: int
    features: int

    @nn.compact
    def __call__(self, fan_in: int) -> jax.Array:
        """The kernel [fan_in, H, Fo]."""
        shape = (fan_in, self.heads, self.features)

        def init(key, shape):  # as DenseGeneral: lecun_normal on the flat [Fi, H * Fo], reshaped
            return nn.initializers.lecun_normal()(key, (fan_in, self.heads * self.features)).reshape(shape)

        return self.param("kernel", init, shape)


class GAT(nn.Module):
    """h'_i = ||_m sum_j A^m_ij W^m h_j, A^m = masked softmax_j LeakyReLU_0.2(a^m . [W^m h_i || W^m h_j])."""

    heads: int = 2
    features: int = 16

    @nn.compact
    def __call__(self, nodes, mask, queries: int, own=None, own_mask=None, return_attention: bool = False):
        """Outputs [H, Fo, Q, ...] of the first Q = `queries` of the S shared `nodes` ([Fi, S, ...],
        mask [S, ...]), each attending to every unmasked shared node and, if given, to its K `own`
        nodes ([Fi_own, Q, K, ...], mask [Q, K, ...]); own nodes may carry only the first Fi_own <= Fi
        features, the others then count as zero (the same attention, without multiplying zeros).

        With `return_attention` also the weights [H, Q, S + K, ...] (shared first).
        """
        h, f, q = self.heads, self.features, queries
        hf = h * f
        w = _Projection(h, f, name="W")(nodes.shape[0])
        a_src = self.param("a_src", nn.initializers.lecun_normal(), (h, f))
        a_dst = self.param("a_dst", nn.initializers.lecun_normal(), (h, f))
        # a . [Wh_i || Wh_j] splits into a_src . Wh_i + a_dst . Wh_j (eq. 35), and a . Wh = (W a) . h,
        # so one product per node set gives the projected nodes and both halves of their logits
        proj = jnp.concatenate([w.reshape(-1, hf), jnp.sum(w * a_dst, -1), jnp.sum(w * a_src, -1)], -1)
        ps = jnp.einsum("i...,ic->c...", nodes, proj)  # [HF + 2H, S, ...]
        wh_s = ps[:hf].reshape((h, f) + ps.shape[1:])  # [H, Fo, S, ...]
        e_src = ps[hf + h :, :q]  # [H, Q, ...]
        logits = [e_src[:, :, None] + ps[hf : hf + h, None]]  # [H, Q, S, ...]
        masks = [jnp.broadcast_to(mask[None], (q,) + mask.shape)]
        if own is not None:
            po = jnp.einsum("i...,ic->c...", own, proj[: own.shape[0], : hf + h])  # [HF + H, Q, K, ...]
            wh_o = po[:hf].reshape((h, f) + po.shape[1:])
            logits.append(e_src[:, :, None] + po[hf:])
            masks.append(own_mask)
        logits = nn.leaky_relu(jnp.concatenate(logits, 2), 0.2)
        attn = masked_softmax(logits, jnp.concatenate(masks, 1)[None], axis=2)  # eq. 36, over j
        s = nodes.shape[1]
        out = jnp.sum(attn[:, None, :, :s] * wh_s[:, :, None], 3)  # eq. 37, [H, Fo, Q, ...]
        if own is not None:
            out = out + jnp.sum(attn[:, None, :, s:] * wh_o, 3)
        return (out, attn) if return_attention else out
