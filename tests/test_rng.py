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


# Random123's known answers for Threefry-2x32 with 20 rounds: (key, counter) -> output
KNOWN = [((0x0, 0x0), (0x0, 0x0), (0x6B200159, 0x99BA4EFE)),
         ((0xFFFFFFFF, 0xFFFFFFFF), (0xFFFFFFFF, 0xFFFFFFFF), (0x1CB996FC, 0xBB002BE7)),
         ((0x13198A2E, 0x03707344), (0x243F6A88, 0x85A308D3), (0xC4923A9C, 0x483DF7A0))]  # fmt: skip


@pytest.mark.parametrize("key,count,want", KNOWN)
def test_threefry_gives_the_known_answers_in_the_package_and_through_jax_random(key, count, want):
    """The package's rounds, and jax.random's primitive lowered with them (`rng.unroll_jax_threefry`)."""
    from jax.extend.random import threefry2x32_p

    words = [jnp.asarray(v, jnp.uint32) for v in (*key, *count)]
    assert [int(x) for x in rng.threefry2x32(*words)] == list(want)
    assert [int(x) for x in jax.jit(lambda *a: threefry2x32_p.bind(*a))(*words)] == list(want)


def test_jax_random_lowers_threefry_without_its_rolled_loop_on_the_cpu():
    if jax.default_backend() != "cpu":
        pytest.skip("the rounds replace the CPU lowering only")
    assert rng.UNROLLED
    lowered = jax.jit(lambda k: jax.random.normal(k, (8,))).lower(jax.random.PRNGKey(0)).as_text()
    assert "stablehlo.while" not in lowered  # JAX's own CPU lowering is a loop of five iterations
