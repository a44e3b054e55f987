"""A dense, masked multi-head graph attention layer (§4.3.2, eq. 35-37).

Shape legend: J nodes, Fi input features, H heads, Fo output features per head.
Written by hand: the graphs have at most a dozen nodes, so dense [J, J] attention is the fast path.
"""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp


def masked_softmax(logits: jax.Array, mask: jax.Array) -> jax.Array:
    """Softmax over the last axis restricted to `mask`; an all-masked row gives zeros (not NaN)."""
    logits = jnp.where(mask, logits, -1e9)
    e = jnp.exp(logits - jax.lax.stop_gradient(jnp.max(logits, -1, keepdims=True))) * mask
    return e / jnp.maximum(jnp.sum(e, -1, keepdims=True), 1e-20)


class GAT(nn.Module):
    """h'_i = ||_m sum_j A^m_ij W^m h_j, A^m = masked softmax_j LeakyReLU_0.2(a^m . [W^m h_i || W^m h_j])."""

    heads: int = 2
    features: int = 16

    @nn.compact
    def __call__(self, h: jax.Array, adjacency: jax.Array, queries: int | None = None, return_attention: bool = False):
        """h [..., J, Fi], adjacency [..., J, J] bool (i attends to j) -> [..., Q, H * Fo].

        `queries` = Q computes the outputs of the first Q nodes only (all J nodes are still
        attended to); the default is every node.
        """
        q = h.shape[-2] if queries is None else queries
        wh = nn.DenseGeneral((self.heads, self.features), use_bias=False, name="W")(h)  # [..., J, H, Fo]
        a_src = self.param("a_src", nn.initializers.lecun_normal(), (self.heads, self.features))
        a_dst = self.param("a_dst", nn.initializers.lecun_normal(), (self.heads, self.features))
        # a . [Wh_i || Wh_j] splits into a_src . Wh_i + a_dst . Wh_j (eq. 35)
        e_src = jnp.einsum("...jhf,hf->...hj", wh[..., :q, :, :], a_src)
        e_dst = jnp.einsum("...jhf,hf->...hj", wh, a_dst)
        logits = nn.leaky_relu(e_src[..., :, None] + e_dst[..., None, :], 0.2)  # [..., H, Q, J]
        attn = masked_softmax(logits, adjacency[..., None, :q, :])  # eq. 36
        out = jnp.einsum("...hij,...jhf->...ihf", attn, wh)  # eq. 37
        out = out.reshape(out.shape[:-2] + (self.heads * self.features,))
        return (out, attn) if return_attention else out
