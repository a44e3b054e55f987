"""Planar flows and the tanh squash with exact log-densities (§4.3.1, eq. 26-30).

Shape legend: F flow layers, D action dimensions. Ten lines of maths each, written by hand:
a library flow would not take its parameters from the actor's feature heads.

A planar layer is f(u) = u + z tanh(w.u + b) (eq. 27) with log|det df/du| = log|1 + psi.z|,
psi = (1 - tanh^2(w.u + b)) w (eq. 28). It is invertible when w.z >= -1; the standard
reparameterisation (Rezende & Mohamed 2015, appendix A) maps a raw z to one that satisfies it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0
_W_EPS = 1e-6  # keeps z's correction finite when w is (nearly) zero
_MARGIN = 1e-3  # w.z >= -1 + margin: float32 rounding must not make a layer singular


def constrain(z: jax.Array, w: jax.Array) -> jax.Array:
    """Reparameterised z ([..., D]) with w.z > -1: z + (m(w.z) - w.z) w / |w|^2, m(x) = -1 + margin + softplus(x)."""
    wz = jnp.sum(w * z, -1, keepdims=True)
    m = -1.0 + _MARGIN + jax.nn.softplus(wz)
    return z + (m - wz) * w / (jnp.sum(w * w, -1, keepdims=True) + _W_EPS)


def planar(u: jax.Array, z: jax.Array, w: jax.Array, b: jax.Array) -> tuple[jax.Array, jax.Array]:
    """One planar layer on u [..., D] (z already constrained): (f(u), log|det df/du|) [..., D], [...]."""
    h = jnp.tanh(jnp.sum(w * u, -1) + b)
    psi_z = (1.0 - h * h) * jnp.sum(w * z, -1)
    return u + z * h[..., None], jnp.log(jnp.abs(1.0 + psi_z))


def flow(u: jax.Array, zs: jax.Array, ws: jax.Array, bs: jax.Array) -> tuple[jax.Array, jax.Array]:
    """F planar layers (zs, ws [..., F, D], bs [..., F]); returns (u_F, sum of log-dets)."""
    total = jnp.zeros(u.shape[:-1])
    for k in range(zs.shape[-2]):
        u, logdet = planar(u, constrain(zs[..., k, :], ws[..., k, :]), ws[..., k, :], bs[..., k])
        total = total + logdet
    return u, total


def gaussian_log_prob(u: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """log N(u; mean, exp(log_std)^2) summed over the last axis."""
    z = (u - mean) * jnp.exp(-log_std)
    return jnp.sum(-0.5 * z * z - log_std - 0.5 * jnp.log(2.0 * jnp.pi), -1)


def tanh_log_det(u: jax.Array) -> jax.Array:
    """log|det d tanh(u)/du| summed over the last axis, stable for large |u|: 2 (log 2 - u - softplus(-2u))."""
    return jnp.sum(2.0 * (jnp.log(2.0) - u - jax.nn.softplus(-2.0 * u)), -1)


def squashed_sample(eps, mean, log_std, zs, ws, bs) -> tuple[jax.Array, jax.Array]:
    """Action in [-1, 1]^D and its exact log-density from a standard-normal draw eps [..., D].

    u0 = mean + std * eps (eq. 26), u_F = flows(u0) (eq. 29), a = tanh(u_F); the density is
    log N(u0) - sum of flow log-dets - log|det tanh'|. With zero flow layers this is the Gaussian actor.
    """
    log_std = jnp.clip(log_std, LOG_STD_MIN, LOG_STD_MAX)
    u0 = mean + jnp.exp(log_std) * eps
    u, flow_logdet = flow(u0, zs, ws, bs)
    return jnp.tanh(u), gaussian_log_prob(u0, mean, log_std) - flow_logdet - tanh_log_det(u)
