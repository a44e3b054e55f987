"""The anchor to a run's start, shared by the algorithms that have one (beyond the paper).

With `--imitation dagger` a learner starts from actors imitated from the heuristic; `--anchor-weight` adds to
its actor loss a pull of the actors' deterministic actions towards those of the start, held fixed, as TD3+BC's
behaviour term (Fujimoto & Gu 2021) pulls towards a dataset's actions. Each algorithm scales it to its own
actor loss: SAC by the critics' mean |Q| (`sac.losses.anchor_pull`), MAPPO not at all, its surrogate being on
standardised advantages.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.algorithms.common.team import masked_mean


def anchor_distance(mode: jax.Array, start_mode: jax.Array, active=None) -> jax.Array:
    """The mean squared distance of deterministic actions [B, N, D] from the start's (no gradient to the start),
    over the searchers where `active` [B, N] holds (None: every one)."""
    return masked_mean(jnp.sum((mode - jax.lax.stop_gradient(start_mode)) ** 2, -1), active)
