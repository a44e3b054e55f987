"""Determinism: same key, same trajectory bit for bit; vmapped equals one by one; step compiles once.

A vmapped program and a single-env program are compiled separately, so they may differ in the
last bits of a float (seen: 1.2e-7 relative after 200 steps, on a return of -129.4 an absolute 1.5e-5), so
they are compared to a few ulps; the same program is bitwise reproducible.
"""

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.env import make
from uavsearch.env.core import reset, step

P = make("S0", "evasive")


def _trajectory(key, n_steps):
    """All states of an auto-resetting run with random actions drawn from the key."""
    bound = jnp.array([P.accel_max, P.turn_rate_max])
    k_reset, k_run = jax.random.split(key)
    _, s = reset(k_reset, P)

    def body(s, k):
        k_a, k_s = jax.random.split(k)
        a = jax.random.uniform(k_a, (P.n_agents, 2), minval=-0.3, maxval=0.3) * bound
        obs, s, r, term, trunc, _ = step(k_s, s, a, P)
        return s, (s, obs, r, term, trunc)

    return jax.lax.scan(body, s, jax.random.split(k_run, n_steps))[1]


RUN = jax.jit(_trajectory, static_argnums=1)


def _leaves_equal(a, b):
    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


def test_same_key_same_trajectory_bitwise():
    a = RUN(jax.random.PRNGKey(3), 600)
    b = RUN(jax.random.PRNGKey(3), 600)
    assert _leaves_equal(a, b)
    assert int(np.sum(np.asarray(a[3]) | np.asarray(a[4]))) >= 2  # several episodes inside the run
    c = RUN(jax.random.PRNGKey(4), 600)
    assert not np.array_equal(np.asarray(a[0].target_pos), np.asarray(c[0].target_pos))


def test_vmapped_equals_one_by_one():
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    batched = jax.jit(jax.vmap(_trajectory, in_axes=(0, None)), static_argnums=1)(keys, 200)
    for i in range(4):
        solo = RUN(keys[i], 200)
        got = jax.tree.map(lambda x: x[i], batched)
        for x, y in zip(jax.tree.leaves(got), jax.tree.leaves(solo)):
            np.testing.assert_allclose(np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64), rtol=1e-6, atol=1e-5)
        np.testing.assert_array_equal(np.asarray(got[0].phase), np.asarray(solo[0].phase))
        np.testing.assert_array_equal(np.asarray(got[3]), np.asarray(solo[3]))


def test_step_compiles_once():
    traces = []

    def counted(key, state, actions):
        traces.append(1)  # runs only while tracing
        return step(key, state, actions, P)

    f = jax.jit(counted)
    _, s = reset(jax.random.PRNGKey(0), P)
    for k in range(5):
        _, s, *_ = f(jax.random.PRNGKey(k), s, jnp.full((3, 2), 0.1 * k))
    assert len(traces) == 1
