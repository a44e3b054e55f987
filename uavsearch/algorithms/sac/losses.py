"""The SAC losses: soft TD target and critic loss (eq. 43), actor loss (eq. 45), temperature loss (eq. 46).

Shape legend: B batch, twin axis 2. Log-densities are of the joint team action.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.algorithms.common.anchor import anchor_distance


def td_target(reward, terminated, next_q, next_logp, alpha, gamma) -> jax.Array:
    """y = r + gamma (1 - terminated) (min_k Q_k(s', a') - alpha log pi(a'|o')); next_q [2, B] -> [B].

    Truncation still bootstraps: only `terminated` stops it.
    """
    soft_v = jnp.min(next_q, 0) - alpha * next_logp
    return reward + gamma * (1.0 - terminated.astype(jnp.float32)) * soft_v


def critic_loss(q: jax.Array, target: jax.Array) -> jax.Array:
    """Sum over the twin of the mean squared Bellman error: q [2, B], target [B] (held fixed)."""
    return jnp.sum(jnp.mean((q - jax.lax.stop_gradient(target)[None]) ** 2, -1))


def actor_loss(q: jax.Array, logp: jax.Array, alpha) -> jax.Array:
    """E[alpha log pi(a|o) - min_k Q_k(s, a)] with a freshly sampled: q [2, B], logp [B]."""
    return jnp.mean(jax.lax.stop_gradient(alpha) * logp - jnp.min(q, 0))


def anchor_pull(q: jax.Array, mode: jax.Array, start_mode: jax.Array, active=None) -> jax.Array:
    """`anchor.anchor_distance` of the actors' deterministic actions [B, N, D] from their start's, times the
    critics' mean |min_k Q| (q [2, B], held fixed): TD3+BC's scaling (Fujimoto & Gu 2021), so that a weight reads
    the same whatever the rewards' scale."""
    return jax.lax.stop_gradient(jnp.mean(jnp.abs(jnp.min(q, 0)))) * anchor_distance(mode, start_mode, active)


def target_entropy(n_agents: int, active=None):
    """H_target = -N dim(a) of the joint action (dim(a) = 2), with N the team's searchers, or on a family each
    transition's active ones (`active` [B, N] -> [B])."""
    return -float(n_agents * 2) if active is None else -2.0 * jnp.sum(active, -1)


def alpha_loss(log_alpha, logp: jax.Array, target_entropy) -> jax.Array:
    """E[-alpha (log pi + H_target)] with alpha = exp(log_alpha) and log pi held fixed (eq. 46); H_target is a
    number, or one per transition [B]."""
    return -jnp.exp(log_alpha) * jnp.mean(jax.lax.stop_gradient(logp) + target_entropy)
