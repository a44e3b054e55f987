"""A plain multilayer perceptron (ReLU hidden layers, linear output)."""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax


class MLP(nn.Module):
    """Dense layers of `hidden` widths with ReLU, then a linear layer of `out` units (if given)."""

    hidden: Sequence[int]
    out: int | None = None

    @nn.compact
    def __call__(self, x: jax.Array) -> jax.Array:
        """x: [..., D] -> [..., hidden[-1] or out]."""
        for width in self.hidden:
            x = nn.relu(nn.Dense(width)(x))
        return nn.Dense(self.out)(x) if self.out is not None else x
