"""The SAC family's networks: per-searcher (or shared) actors and the twin critic, with their apply helpers.

Shape legend: B batch, N searchers, O observation size, D = 2 action dimensions.
Per-searcher actor parameters are stacked on a leading [N] axis and applied with one vmap.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.networks.actors import ActionDist, Actor
from uavsearch.networks.critics import GraphCritic, MLPCritic, Twin


class Networks(NamedTuple):
    """The actor module (one searcher), the twin critic module, and whether the actor is shared."""

    actor: Actor
    critic: Twin
    share_actor: bool

    def init(self, key: jax.Array, obs: jax.Array, graph):
        """(actor params, critic params) for one example team observation obs [N, O]."""
        k_actor, k_critic, k_drop = jax.random.split(key, 3)
        n = obs.shape[0]
        if self.share_actor:
            actor = self.actor.init(k_actor, obs[0])
        else:
            actor = jax.vmap(self.actor.init)(jax.random.split(k_actor, n), obs)
        joint_obs, joint_act = obs.reshape(1, -1), jnp.zeros((1, n * self.actor.action_dim))
        graph1 = jax.tree.map(lambda x: x[None], graph)
        critic = self.critic.init({"params": k_critic, "dropout": k_drop}, joint_obs, joint_act, graph1)
        return actor, critic

    def dists(self, actor_params, obs: jax.Array) -> ActionDist:
        """Every searcher's action distribution; obs [..., N, O] -> fields [..., N, ...]."""
        axis = obs.ndim - 2
        in_params = None if self.share_actor else 0
        return jax.vmap(self.actor.apply, in_axes=(in_params, axis), out_axes=axis)(actor_params, obs)

    def sample(self, key: jax.Array, actor_params, obs: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Reparameterised team actions [..., N, D] in [-1, 1] and the joint log-density [...]."""
        actions, logp = self.dists(actor_params, obs).sample(key)
        return actions, jnp.sum(logp, -1)

    def q(self, critic_params, obs, actions, graph, key_dropout=None) -> jax.Array:
        """Twin soft Q values [2, B] of team obs [B, N, O] and actions [B, N, D]; dropout only with a key."""
        b = obs.shape[0]
        args = (obs.reshape(b, -1), actions.reshape(b, -1), graph)
        if key_dropout is None:
            return self.critic.apply(critic_params, *args, True)
        return self.critic.apply(critic_params, *args, False, rngs={"dropout": key_dropout})


def make_networks(config: SACConfig) -> Networks:
    """The actor and twin critic the config's variant asks for."""
    actor = Actor(hidden=config.hidden, flows=config.flows if config.use_flows else 0)
    if config.use_graph:
        critic = GraphCritic(hidden=config.hidden, heads=config.heads, gat_features=config.gat_features,
                             dropout=config.dropout)  # fmt: skip
    else:
        critic = MLPCritic(hidden=config.hidden)
    return Networks(actor, Twin(critic), config.share_actor)
