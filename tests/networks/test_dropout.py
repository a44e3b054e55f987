"""Hash dropout: the drop rate and rescaling, determinism, and masks that do not depend on the layout."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.networks.dropout import HashDropout


def _apply(module, x, seed=5):
    return module.apply({}, x, False, rngs={"dropout": jax.random.PRNGKey(seed)})


def test_drops_about_the_rate_and_rescales_the_rest():
    x = jnp.ones((512, 256))
    y = np.asarray(_apply(HashDropout(0.3), x))
    dropped = float(np.mean(y == 0.0))
    assert abs(dropped - 0.3) < 0.01  # 131,072 draws: sd of the fraction ~0.0013
    np.testing.assert_allclose(y[y != 0.0], 1.0 / 0.7, rtol=1e-6)
    np.testing.assert_array_equal(HashDropout(0.3).apply({}, x, True), x)  # deterministic: untouched
    np.testing.assert_array_equal(_apply(HashDropout(0.3), x), y)  # same key, same mask
    assert not np.array_equal(np.asarray(_apply(HashDropout(0.3), x, seed=6)), y)


def test_features_first_layout_gets_the_mask_of_the_batch_first_layout():
    x = jax.random.normal(jax.random.PRNGKey(0), (256, 192))
    batch_first = _apply(HashDropout(0.3), x)
    features_first = _apply(HashDropout(0.3, features_first=True), x.T)
    np.testing.assert_array_equal(features_first, batch_first.T)
