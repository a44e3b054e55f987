"""The MLP on an input given in parts is the MLP on their concatenation, with the same parameters."""

from __future__ import annotations

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.networks.mlp import MLP


@pytest.mark.parametrize("out", [None, 1])
def test_parts_give_the_concatenated_input_values_parameters_and_gradients(out):
    a, b, c = (jax.random.normal(k, (5, d)) for k, d in zip(jax.random.split(jax.random.PRNGKey(0), 3), (7, 2, 3)))
    mlp = MLP((8, 6), out=out)
    whole = jnp.concatenate([a, b, c], -1)
    p = mlp.init(jax.random.PRNGKey(1), whole)
    assert jax.tree.structure(p) == jax.tree.structure(mlp.init(jax.random.PRNGKey(1), (a, b, c)))
    for x, y in zip(jax.tree.leaves(p), jax.tree.leaves(mlp.init(jax.random.PRNGKey(1), (a, b, c)))):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_allclose(mlp.apply(p, (a, b, c)), mlp.apply(p, whole), rtol=1e-6, atol=1e-6)
    g_parts = jax.grad(lambda p, b: jnp.sum(mlp.apply(p, (a, b, c)) ** 2), (0, 1))(p, b)
    g_whole = jax.grad(lambda p, b: jnp.sum(mlp.apply(p, jnp.concatenate([a, b, c], -1)) ** 2), (0, 1))(p, b)
    for x, y in zip(jax.tree.leaves(g_parts), jax.tree.leaves(g_whole)):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)


class _DenseStack(nn.Module):
    """Reference: flax's own Dense layers, ReLU between them."""

    @nn.compact
    def __call__(self, x):
        x = nn.relu(nn.Dense(6)(x))
        return nn.Dense(2)(x)


def test_one_array_matches_flax_dense_layers():
    """Same names and initial values as a stack of nn.Dense, and the same outputs."""
    x = jax.random.normal(jax.random.PRNGKey(2), (4, 5))
    mine, ref = MLP((6,), out=2).init(jax.random.PRNGKey(3), x), _DenseStack().init(jax.random.PRNGKey(3), x)
    assert jax.tree.structure(mine) == jax.tree.structure(ref)
    for a, b in zip(jax.tree.leaves(mine), jax.tree.leaves(ref)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(MLP((6,), out=2).apply(ref, x), _DenseStack().apply(ref, x), rtol=1e-6, atol=1e-6)
