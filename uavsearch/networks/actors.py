"""The planar-flow actor of §4.3.1 (eq. 26-30), with zero flows the Gaussian actor, and MADDPG's tanh actor.

Shape legend: B batch, O observation size, D = 2 action dimensions, F flow layers.
"""

from __future__ import annotations

from typing import NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from uavsearch import rng
from uavsearch.networks.flows import LOG_STD_MAX, LOG_STD_MIN, gaussian_log_prob, squashed_sample
from uavsearch.networks.mlp import MLP, DenseParams


class ActionDist(NamedTuple):
    """Parameters of one searcher's action distribution (leading batch axes allowed)."""

    mean: jax.Array  # [..., D]
    log_std: jax.Array  # [..., D] (clamped when sampled)
    zs: jax.Array  # [..., F, D]
    ws: jax.Array  # [..., F, D]
    bs: jax.Array  # [..., F]

    @staticmethod
    def gaussian(mean: jax.Array, log_std: jax.Array) -> "ActionDist":
        """The squashed Gaussian with no flows: mean and log-std [..., D], empty flow parameters."""
        lead, d = mean.shape[:-1], mean.shape[-1]
        zeros = jnp.zeros(lead + (0, d))
        return ActionDist(mean, log_std, zeros, zeros, jnp.zeros(lead + (0,)))

    def sample(self, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(action in [-1, 1]^D, exact log-density) of one reparameterised draw."""
        return squashed_sample(rng.normal(key, self.mean.shape), *self)

    def mode(self) -> jax.Array:
        """The deterministic action: the mean pushed through the flows and the squash."""
        return squashed_sample(jnp.zeros_like(self.mean), *self)[0]

    def clamped_log_std(self) -> jax.Array:
        """log-std clamped to [LOG_STD_MIN, LOG_STD_MAX], as every draw uses it."""
        return jnp.clip(self.log_std, LOG_STD_MIN, LOG_STD_MAX)

    def pre_squash_log_prob(self, u: jax.Array) -> jax.Array:
        """Gaussian log-density of pre-squash samples u [..., D] (no flows, no squash), summed over D."""
        return gaussian_log_prob(u, self.mean, self.clamped_log_std())

    def pre_squash(self, eps: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(u = mean + std eps, its Gaussian log-density) for standard-normal eps [..., D], before any flow.

        With no flows, tanh(u) is the action, and in a ratio of two densities of the same u the
        squash's Jacobian cancels: what PPO needs.
        """
        u = self.mean + jnp.exp(self.clamped_log_std()) * eps
        return u, self.pre_squash_log_prob(u)


def dense_heads(h: jax.Array, widths: dict[str, int]) -> list[jax.Array]:
    """Several dense heads on the same features h [..., H] as one matmul; one output per name.

    Each head keeps the parameters an `nn.Dense` of that name would have (checkpoints load either
    way), and one [H, sum of widths] product replaces up to five thin ones, in the forward and the
    backward pass. Call it inside a compact method.
    """
    kernels, biases = zip(*(DenseParams(w, name=name)(h.shape[-1]) for name, w in widths.items()))
    out = h @ jnp.concatenate(kernels, -1) + jnp.concatenate(biases, -1)
    return jnp.split(out, np.cumsum(list(widths.values()))[:-1].tolist(), -1)


def torso_features(actor: nn.Module, obs: jax.Array) -> jax.Array:
    """The features an actor's heads read: its torso's, or its MLP's (`layers` of `hidden` units); called inside
    the actor's compact method, so the MLP's parameters are the actor's own ("MLP_0")."""
    return MLP((actor.hidden,) * actor.layers)(obs) if actor.torso is None else actor.torso(obs)


class Actor(nn.Module):
    """MLP_i (ReLU) -> FC_u, FC_sigma (eq. 26) and, for F > 0, FC_z, FC_w, FC_b (eq. 30)."""

    hidden: int = 64
    layers: int = 2
    flows: int = 4
    action_dim: int = 2
    torso: nn.Module | None = None  # features of the observation in place of MLP_i (`networks/entity.py`)

    @nn.compact
    def __call__(self, obs: jax.Array) -> ActionDist:
        """obs [..., O] -> ActionDist."""
        h = torso_features(self, obs)
        d, f = self.action_dim, self.flows
        widths = {"fc_u": d, "fc_sigma": d} | ({"fc_z": f * d, "fc_w": f * d, "fc_b": f} if f else {})
        mean, log_std, *flow = dense_heads(h, widths)
        if f == 0:
            return ActionDist.gaussian(mean, log_std)
        lead = obs.shape[:-1]
        zs, ws, bs = flow
        return ActionDist(mean, log_std, zs.reshape(lead + (f, d)), ws.reshape(lead + (f, d)), bs)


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


class TorsoActor(nn.Module):
    """The fields of an actor on a torso: the MLP's width and depth, the action's, and a torso in the MLP's place."""

    hidden: int = 64
    layers: int = 2
    action_dim: int = 2
    torso: nn.Module | None = None  # features of the observation in place of the MLP (`networks/entity.py`)


class TanhActor(TorsoActor):
    """MLP (ReLU) -> FC -> tanh: the deterministic actor of MADDPG."""

    @nn.compact
    def __call__(self, obs: jax.Array) -> Deterministic:
        """obs [..., O] -> Deterministic action in [-1, 1]^D."""
        return Deterministic(jnp.tanh(nn.Dense(self.action_dim, name="fc_a")(torso_features(self, obs))))
