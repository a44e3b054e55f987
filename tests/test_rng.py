"""The unrolled Threefry draws give exactly jax.random's bits."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch import rng


def _data(keys):
    return np.asarray(jax.random.key_data(keys) if jnp.issubdtype(keys.dtype, jax.dtypes.prng_key) else keys)


@pytest.mark.parametrize("make_key", [jax.random.PRNGKey, jax.random.key])
@pytest.mark.parametrize("num", [1, 2, 7])
def test_split_equals_jax(make_key, num):
    key = make_key(11)
    np.testing.assert_array_equal(_data(rng.split(key, num)), _data(jax.random.split(key, num)))


@pytest.mark.parametrize("make_key", [jax.random.PRNGKey, jax.random.key])
@pytest.mark.parametrize("shape, lo, hi", [((), 0.0, 1.0), ((1, 17), 0.0, 1.0), ((3, 5), -0.3, 0.7)])
def test_uniform_equals_jax(make_key, shape, lo, hi):
    key = make_key(5)
    np.testing.assert_array_equal(rng.uniform(key, shape, lo, hi), jax.random.uniform(key, shape, jnp.float32, lo, hi))


@pytest.mark.parametrize("make_key", [jax.random.PRNGKey, jax.random.key])
@pytest.mark.parametrize("shape", [(), (2,), (256, 3, 2)])
def test_normal_equals_jax(make_key, shape):
    key = make_key(9)
    np.testing.assert_array_equal(rng.normal(key, shape), jax.random.normal(key, shape, jnp.float32))


def test_vmapped_and_jitted_draws_equal_jax():
    keys = jax.random.split(jax.random.PRNGKey(1), 64)
    ours = jax.jit(jax.vmap(lambda k: (rng.uniform(k, (4,), -2.0, 2.0), rng.split(k, 3), rng.normal(k, (3,)))))(keys)
    ref = jax.vmap(lambda k: (jax.random.uniform(k, (4,), minval=-2.0, maxval=2.0), jax.random.split(k, 3),
                              jax.random.normal(k, (3,))))(keys)  # fmt: skip
    for a, b in zip(ours, ref):
        np.testing.assert_array_equal(a, b)


def test_other_key_implementations_fall_back_to_jax():
    key = jax.random.key(3, impl="rbg")
    np.testing.assert_array_equal(_data(rng.split(key)), _data(jax.random.split(key)))
    np.testing.assert_array_equal(rng.uniform(key, (3,)), jax.random.uniform(key, (3,)))
    np.testing.assert_array_equal(rng.normal(key, (3,)), jax.random.normal(key, (3,)))


def test_uniform_stays_inside_its_bounds():
    u = rng.uniform(jax.random.PRNGKey(0), (100_000,), -1.5, 2.5)
    assert float(u.min()) >= -1.5 and float(u.max()) < 2.5
    assert abs(float(u.mean()) - 0.5) < 0.02  # mean of U(-1.5, 2.5); std of the mean ~0.004


@pytest.mark.parametrize("make_key", [jax.random.PRNGKey, jax.random.key])
@pytest.mark.parametrize("lo, hi", [(0, 1), (0, 7), (3, 300), (0, 500_000), (5, 5), (9, 2), (-2**31, 2**31 - 1)])
def test_randint_equals_jax(make_key, lo, hi):
    key = make_key(4)
    np.testing.assert_array_equal(rng.randint(key, (256,), lo, hi), jax.random.randint(key, (256,), lo, hi))


def test_randint_with_a_traced_bound_equals_jax():
    ours = jax.jit(lambda k, m: rng.randint(k, (64,), 0, m))
    ref = jax.jit(lambda k, m: jax.random.randint(k, (64,), 0, m))
    for m in (0, 1, 300, 10_000):
        np.testing.assert_array_equal(ours(jax.random.PRNGKey(1), jnp.int32(m)), ref(jax.random.PRNGKey(1), jnp.int32(m)))
