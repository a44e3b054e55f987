"""A plain multilayer perceptron (ReLU hidden layers, linear output), whose input may come in parts."""

from __future__ import annotations

import functools
from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp


class DenseParams(nn.Module):
    """The kernel and bias of an `nn.Dense` (same names, shapes and initial values), not applied."""

    features: int

    @nn.compact
    def __call__(self, fan_in: int) -> tuple[jax.Array, jax.Array]:
        """(kernel [fan_in, features], bias [features])."""
        kernel = self.param("kernel", nn.initializers.lecun_normal(), (fan_in, self.features))
        return kernel, self.param("bias", nn.initializers.zeros_init(), (self.features,))


class MLP(nn.Module):
    """Dense layers of `hidden` widths with ReLU, then a linear layer of `out` units (if given).

    The input is one array [..., D] or a tuple of parts [..., D_i] that stand for their
    concatenation (same parameters, same values): the first layer multiplies each part by its own
    rows of the kernel. No concatenated copy is made, and a part that is constant under
    differentiation (a critic's observation when only its action is differentiated) costs no
    backward work.
    """

    hidden: Sequence[int]
    out: int | None = None

    @nn.compact
    def __call__(self, x: jax.Array | tuple[jax.Array, ...]) -> jax.Array:
        """x: [..., D] or parts [..., D_i] -> [..., hidden[-1] or out]."""
        parts = tuple(x) if isinstance(x, (tuple, list)) else (x,)
        widths = tuple(self.hidden) + ((self.out,) if self.out is not None else ())
        if not widths:  # no layers: the input itself
            return jnp.concatenate(parts, -1)
        kernel, bias = DenseParams(widths[0], name="Dense_0")(sum(p.shape[-1] for p in parts))
        starts = [0]
        for p in parts:
            starts.append(starts[-1] + p.shape[-1])
        products = [p @ kernel[a:b] for p, a, b in zip(parts, starts, starts[1:])]
        x = functools.reduce(jnp.add, products) + bias
        for i, width in enumerate(widths[1:], 1):
            x = nn.Dense(width, name=f"Dense_{i}")(nn.relu(x))
        return nn.relu(x) if self.out is None else x
