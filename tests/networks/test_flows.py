"""Planar flows and the squashed flow policy: log-dets against jax.jacobian, invertibility, normalisation."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.networks.flows import constrain, flow, gaussian_log_prob, planar, squashed_sample

D, F = 2, 4


def _raw(key, scale=1.0):
    """Random raw flow parameters (z, w [F, D], b [F]) and a base Gaussian."""
    k = jax.random.split(key, 5)
    zs = scale * jax.random.normal(k[0], (F, D))
    ws = scale * jax.random.normal(k[1], (F, D))
    bs = scale * jax.random.normal(k[2], (F,))
    mean = 0.3 * jax.random.normal(k[3], (D,))
    log_std = -0.7 + 0.2 * jax.random.normal(k[4], (D,))
    return mean, log_std, zs, ws, bs


@pytest.mark.parametrize("seed", range(5))
def test_planar_log_det_matches_jacobian(seed):
    k = jax.random.split(jax.random.PRNGKey(seed), 4)
    u, z, w = (jax.random.normal(kk, (D,)) for kk in k[:3])
    b = jax.random.normal(k[3], ())
    z = constrain(z, w)
    jac = jax.jacobian(lambda x: planar(x, z, w, b)[0])(u)
    assert float(planar(u, z, w, b)[1]) == pytest.approx(float(jnp.log(jnp.abs(jnp.linalg.det(jac)))), abs=1e-5)


def test_constraint_holds_for_random_and_tiny_w():
    key = jax.random.PRNGKey(0)
    z = 10.0 * jax.random.normal(key, (10_000, D))
    for w_scale in (3.0, 1.0, 1e-2, 1e-4, 0.0):
        w = w_scale * jax.random.normal(jax.random.fold_in(key, 1), (10_000, D))
        wz = jnp.sum(w * constrain(z, w), -1)
        assert bool(jnp.all(jnp.isfinite(wz)))
        assert float(jnp.min(wz)) >= -1.0, w_scale


@pytest.mark.parametrize("seed", range(4))
def test_squashed_log_prob_is_the_change_of_variables_density(seed):
    mean, log_std, zs, ws, bs = _raw(jax.random.PRNGKey(seed))
    eps = jax.random.normal(jax.random.PRNGKey(100 + seed), (D,))
    u0 = mean + jnp.exp(log_std) * eps

    a, logp = squashed_sample(eps, mean, log_std, zs, ws, bs)
    with jax.enable_x64(True):  # the reference in float64: 1 - tanh^2 near saturation needs it
        args64 = [jnp.asarray(np.asarray(x), jnp.float64) for x in (u0, mean, log_std, zs, ws, bs)]
        u64, mean64, log_std64, zs64, ws64, bs64 = args64
        full64 = lambda u: jnp.tanh(flow(u, zs64, ws64, bs64)[0])  # noqa: E731
        jac = jax.jacobian(full64)(u64)
        expected = gaussian_log_prob(u64, mean64, log_std64) - jnp.log(jnp.abs(jnp.linalg.det(jac)))
        np.testing.assert_allclose(a, full64(u64), atol=1e-5)
        assert float(logp) == pytest.approx(float(expected), abs=1e-4)


def _invert_planar(y, z, w, b):
    """Solve u + z tanh(w.u + b) = y: bisection on alpha = w.u (monotone when w.z >= -1)."""
    wy, wz = jnp.sum(w * y, -1), jnp.sum(w * z)
    lo, hi = wy - jnp.abs(wz) - 1.0, wy + jnp.abs(wz) + 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        too_big = mid + wz * jnp.tanh(mid + b) > wy
        lo, hi = jnp.where(too_big, lo, mid), jnp.where(too_big, mid, hi)
    alpha = 0.5 * (lo + hi)
    return y - z * jnp.tanh(alpha + b)[..., None]


@pytest.mark.parametrize("seed", range(3))
def test_density_integrates_to_one_over_the_action_box(seed):
    """Density on a grid of actions, by inverting tanh and each flow (an independent route)."""
    mean, log_std, zs, ws, bs = _raw(jax.random.PRNGKey(seed), scale=0.7)
    n = 600
    g = (jnp.arange(n) + 0.5) / n * 2.0 - 1.0
    a = jnp.stack(jnp.meshgrid(g, g, indexing="ij"), -1).reshape(-1, D)
    u = jnp.arctanh(a)
    log_density = -jnp.sum(jnp.log1p(-a * a), -1)  # inverse tanh
    layers = [(constrain(zs[k], ws[k]), ws[k], bs[k]) for k in range(F)]
    for z, w, b in reversed(layers):
        u = _invert_planar(u, z, w, b)
        log_density = log_density - planar(u, z, w, b)[1]
    log_density = log_density + gaussian_log_prob(u, mean, log_std)
    integral = float(jnp.sum(jnp.exp(log_density)) * (2.0 / n) ** 2)
    assert integral == pytest.approx(1.0, abs=0.02)


def test_log_prob_finite_for_saturated_pre_tanh_values():
    mean, log_std, zs, ws, bs = _raw(jax.random.PRNGKey(0))
    for u_target in (20.0, -20.0):
        # a base mean far out with no flows drives the pre-tanh value to +-20
        a, logp = squashed_sample(jnp.zeros(D), jnp.full(D, u_target), log_std, zs[:0], ws[:0], bs[:0])
        assert bool(jnp.isfinite(logp)), u_target
        a, logp = squashed_sample(jnp.zeros(D), jnp.full(D, u_target), log_std, zs, ws, bs)
        assert bool(jnp.isfinite(logp)), u_target
        g = jax.grad(lambda m: squashed_sample(jnp.zeros(D), m, log_std, zs, ws, bs)[1])(jnp.full(D, u_target))
        assert bool(jnp.all(jnp.isfinite(g)))
