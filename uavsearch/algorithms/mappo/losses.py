"""MAPPO's pieces of maths: GAE, the clipped surrogate, the clipped value loss, the Gaussian entropy.

Shape legend: T steps, B samples, N searchers. The team reward gives one advantage per team step,
shared by the searchers' surrogates.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.algorithms.common.team import masked_mean  # noqa: F401 (MAPPO's losses read it as losses.masked_mean)
from uavsearch.networks.actors import ActionDist


def gae(reward, value, next_value, done, gamma: float, lam: float) -> tuple[jax.Array, jax.Array]:
    """(advantages, returns) [T, ...] by a reverse scan.

    next_value[t] is what step t bootstraps from: V(s_{t+1}) normally, V(true final state) after a
    truncation, 0 after a termination; `done` (terminated or truncated) cuts the recursion.
    """

    def back(carry, x):
        r, v, nv, d = x
        delta = r + gamma * nv - v
        adv = delta + gamma * lam * (1.0 - d) * carry
        return adv, adv

    _, adv = jax.lax.scan(back, jnp.zeros_like(reward[0]), (reward, value, next_value, done.astype(jnp.float32)),
                          reverse=True)  # fmt: skip
    return adv, adv + value


def surrogate_loss(logp_new, logp_old, advantage, clip: float, active=None) -> jax.Array:
    """-E[min(rho A, clip(rho, 1 - eps, 1 + eps) A)], rho = exp(logp_new - logp_old): logp [B, N], advantage [B];
    the mean over the searchers where `active` [B, N] holds, if given."""
    ratio = jnp.exp(logp_new - logp_old)
    adv = advantage[:, None]
    return -masked_mean(jnp.minimum(ratio * adv, jnp.clip(ratio, 1.0 - clip, 1.0 + clip) * adv), active)


def value_loss(value, value_old, returns, clip: float) -> jax.Array:
    """0.5 E[max((V - R)^2, (V_old + clip(V - V_old, -eps, eps) - R)^2)]: all [B]."""
    clipped = value_old + jnp.clip(value - value_old, -clip, clip)
    return 0.5 * jnp.mean(jnp.maximum((value - returns) ** 2, (clipped - returns) ** 2))


def squashed_entropy(key: jax.Array, dist: ActionDist) -> jax.Array:
    """One-draw estimate of the entropy of the actions themselves (after tanh), per searcher [..., N].

    Unlike the pre-squash Gaussian's entropy, which grows without bound as the std grows while
    the squashed actions pile up at the bounds, this is bounded by the uniform's log 4 per searcher.
    """
    return -dist.sample(key)[1]
