"""A masked multi-head graph attention layer on neighbour lists (§4.3.2, eq. 35-37).

Shape legend: Q query nodes, S shared neighbours, K own neighbours per query, Fi input features,
H heads, Fo output features per head. Written by hand: the graphs have at most
a dozen nodes. Rather than a dense [J, J] adjacency, each query's neighbours are the nodes every
query sees (MHGAT-O: the searchers; MHGAT-T: the searchers and the target) and, optionally, a
padded list of its own (MHGAT-O: the searcher's K obstacles), each with a mask. That is the same
attention over the same neighbours, with no work on pairs that can never attend to each other;
the MHGAT critic only needs the searchers' outputs, so only they are queries.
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


class GAT(nn.Module):
    """h'_i = ||_m sum_j A^m_ij W^m h_j, A^m = masked softmax_j LeakyReLU_0.2(a^m . [W^m h_i || W^m h_j])."""

    heads: int = 2
    features: int = 16

    @nn.compact
    def __call__(self, query, shared, shared_mask, own=None, own_mask=None, return_attention: bool = False):
        """Outputs [..., Q, H * Fo] of the Q query nodes, each attending to its neighbours: the S
        `shared` nodes every query sees (features [..., S, Fi], mask [..., S]) and, if given, K nodes
        of its `own` (features [..., Q, K, Fi], mask [..., Q, K]). query is [..., Q, Fi].

        With `return_attention` also the weights [..., Q, S + K, H] (shared first).
        """
        w = nn.DenseGeneral((self.heads, self.features), use_bias=False, name="W")
        a_src = self.param("a_src", nn.initializers.lecun_normal(), (self.heads, self.features))
        a_dst = self.param("a_dst", nn.initializers.lecun_normal(), (self.heads, self.features))
        # a . [Wh_i || Wh_j] splits into a_src . Wh_i + a_dst . Wh_j (eq. 35). Products and sums, not
        # einsums: XLA:CPU hands these einsums to its dot library as about a thousand tiny products;
        # NGASAC's whole update took about 15% longer with einsums here (paired runs, one process)
        wh_s = w(shared)  # [..., S, H, Fo], projected once for every query
        e_src = jnp.sum(w(query) * a_src, -1)[..., :, None, :]  # [..., Q, 1, H]
        logits = [e_src + jnp.sum(wh_s * a_dst, -1)[..., None, :, :]]  # [..., Q, S, H]
        q = query.shape[-2]
        mask = [jnp.broadcast_to(shared_mask[..., None, :], shared_mask.shape[:-1] + (q, shared.shape[-2]))]
        if own is not None:
            wh_o = w(own)  # [..., Q, K, H, Fo]
            logits.append(e_src + jnp.sum(wh_o * a_dst, -1))
            mask.append(own_mask)
        logits = nn.leaky_relu(jnp.concatenate(logits, -2), 0.2)
        attn = masked_softmax(logits, jnp.concatenate(mask, -1)[..., None], axis=-2)  # eq. 36, over j
        s = shared.shape[-2]
        out = jnp.sum(attn[..., :s, :, None] * wh_s[..., None, :, :, :], -3)  # eq. 37, [..., Q, H, Fo]
        if own is not None:
            out = out + jnp.sum(attn[..., s:, :, None] * wh_o, -3)
        out = out.reshape(out.shape[:-2] + (self.heads * self.features,))
        return (out, attn) if return_attention else out
