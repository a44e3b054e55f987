"""The planar-flow actor of §4.3.1 (eq. 26-30), with zero flows the Gaussian actor, and MADDPG's tanh actor.

Shape legend: B batch, O observation size, D = 2 action dimensions, F flow layers.
"""

from __future__ import annotations

from typing import NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp

from uavsearch.networks.flows import squashed_sample
from uavsearch.networks.mlp import MLP


class ActionDist(NamedTuple):
    """Parameters of one searcher's action distribution (leading batch axes allowed)."""

    mean: jax.Array  # [..., D]
    log_std: jax.Array  # [..., D] (clamped when sampled)
    zs: jax.Array  # [..., F, D]
    ws: jax.Array  # [..., F, D]
    bs: jax.Array  # [..., F]

    def sample(self, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(action in [-1, 1]^D, exact log-density) of one reparameterised draw."""
        return squashed_sample(jax.random.normal(key, self.mean.shape), *self)

    def mode(self) -> jax.Array:
        """The deterministic action: the mean pushed through the flows and the squash."""
        return squashed_sample(jnp.zeros_like(self.mean), *self)[0]


class Actor(nn.Module):
    """MLP_i (ReLU) -> FC_u, FC_sigma (eq. 26) and, for F > 0, FC_z, FC_w, FC_b (eq. 30)."""

    hidden: int = 64
    layers: int = 2
    flows: int = 4
    action_dim: int = 2

    @nn.compact
    def __call__(self, obs: jax.Array) -> ActionDist:
        """obs [..., O] -> ActionDist."""
        h = MLP((self.hidden,) * self.layers)(obs)
        d, f = self.action_dim, self.flows
        mean, log_std = nn.Dense(d, name="fc_u")(h), nn.Dense(d, name="fc_sigma")(h)
        lead = obs.shape[:-1]
        if f == 0:
            zeros = jnp.zeros(lead + (0, d))
            return ActionDist(mean, log_std, zeros, zeros, jnp.zeros(lead + (0,)))
        zs = nn.Dense(f * d, name="fc_z")(h).reshape(lead + (f, d))
        ws = nn.Dense(f * d, name="fc_w")(h).reshape(lead + (f, d))
        bs = nn.Dense(f, name="fc_b")(h)
        return ActionDist(mean, log_std, zs, ws, bs)


class Deterministic(NamedTuple):
    """A deterministic action, with the same interface as ActionDist (its log-density is 0 by convention)."""

    action: jax.Array  # [..., D] in [-1, 1]

    def sample(self, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(the action, zeros): there is nothing to draw."""
        del key
        return self.action, jnp.zeros(self.action.shape[:-1])

    def mode(self) -> jax.Array:
        """The action."""
        return self.action


class TanhActor(nn.Module):
    """MLP (ReLU) -> FC -> tanh: the deterministic actor of MADDPG."""

    hidden: int = 64
    layers: int = 2
    action_dim: int = 2

    @nn.compact
    def __call__(self, obs: jax.Array) -> Deterministic:
        """obs [..., O] -> Deterministic action in [-1, 1]^D."""
        h = MLP((self.hidden,) * self.layers)(obs)
        return Deterministic(jnp.tanh(nn.Dense(self.action_dim, name="fc_a")(h)))
