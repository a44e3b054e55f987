"""MADDPG's losses: the critic's TD target and error, and each actor's deterministic policy gradient loss.

Shape legend: B batch, N searchers, D = 2 action dimensions.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def td_target(reward, terminated, next_q, gamma) -> jax.Array:
    """y = r + gamma (1 - terminated) Q'(s', mu'(o')): next_q [B] from the target networks; truncation bootstraps."""
    return reward + gamma * (1.0 - terminated.astype(jnp.float32)) * next_q


def critic_loss(q: jax.Array, target: jax.Array) -> jax.Array:
    """Mean squared Bellman error, target held fixed: q, target [B]."""
    return jnp.mean((q - jax.lax.stop_gradient(target)) ** 2)


def own_action_mixes(policy_actions: jax.Array, replay_actions: jax.Array) -> jax.Array:
    """[N, B, N, D]: for each searcher i, the replayed team action with searcher i's replaced by mu_i(o_i)."""
    n = policy_actions.shape[-2]
    own = jnp.eye(n, dtype=bool)[:, None, :, None]  # [N(i), 1, N(j), 1]
    return jnp.where(own, policy_actions[None], replay_actions[None])


def actor_loss(q_mixed: jax.Array) -> jax.Array:
    """sum_i E[-Q(s, a_1..mu_i(o_i)..a_N)]: q_mixed [N, B] of `own_action_mixes`."""
    return jnp.sum(-jnp.mean(q_mixed, -1))
