"""The SAC family's networks: per-searcher (or shared) actors and the twin critic, with their apply helpers.

Shape legend: B batch, N searchers, O observation size, D = 2 action dimensions.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from uavsearch import rng
from uavsearch.algorithms.common.team import apply_actors, init_actors, masked_actions, shares_actor
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.networks.actors import Actor
from uavsearch.networks.critics import GraphCritic, MLPCritic, SetCritic, Twin
from uavsearch.networks.entity import entity_torso
from uavsearch.networks.flows import squashed_sample


def make_actor(config, params) -> Actor:
    """The planar-flow actor, or the Gaussian one for the variants without flows, for the observations of
    `params`: on an MLP torso, or with `actor="entity"` the entity torso (`networks/entity.py`)."""
    torso = entity_torso(params, config.hidden) if config.actor == "entity" else None
    return Actor(hidden=config.hidden, flows=config.flows if config.use_flows else 0, torso=torso)


class Networks(NamedTuple):
    """The actor module (one searcher), the twin critic module, and whether the actor is shared."""

    actor: Actor
    critic: Twin
    share_actor: bool
    pooled: bool = False  # the critic is a SetCritic: it reads the searchers present where the others read the graph

    def init(self, key: jax.Array, obs: jax.Array, graph):
        """(actor params, critic params) for one example team observation obs [N, O]."""
        k_actor, k_critic, k_drop = jax.random.split(key, 3)
        n = obs.shape[0]
        actor = init_actors(self.actor, k_actor, obs, self.share_actor)
        joint_obs, joint_act = obs.reshape(1, -1), jnp.zeros((1, n * self.actor.action_dim))
        graph1 = None if self.pooled else jax.tree.map(lambda x: x[None], graph)  # a set critic: every searcher
        critic = self.critic.init({"params": k_critic, "dropout": k_drop}, joint_obs, joint_act, graph1)
        return actor, critic

    def sample(self, key: jax.Array, actor_params, obs: jax.Array, active=None) -> tuple[jax.Array, jax.Array]:
        """Reparameterised team actions [..., N, D] in [-1, 1] and the joint log-density [...] of the active
        searchers (`active` [..., N]; None: every one).

        The heads, flows and log-densities stay agent-major ([N, ..., D]) and only the actions move
        back, which saves transposed copies of every head (benchmarks/update_latency.py). The normal
        draws are those of the [..., N, D] layout.
        """
        dist = apply_actors(self.actor, actor_params, obs, self.share_actor, agent_major=True)
        eps = jnp.moveaxis(rng.normal(key, obs.shape[:-1] + (self.actor.action_dim,)), -2, 0)
        actions, logp = squashed_sample(eps, *dist)
        if active is not None:
            logp = jnp.where(jnp.moveaxis(active, -1, 0), logp, 0.0)
        return jnp.moveaxis(actions, 0, -2), jnp.sum(logp, 0)

    def mode(self, actor_params, obs: jax.Array) -> jax.Array:
        """The team's deterministic actions [..., N, D] in [-1, 1] (the mean through the flows and the squash)."""
        return apply_actors(self.actor, actor_params, obs, self.share_actor).mode()

    def q(self, critic_params, obs, actions, graph, key_dropout=None, active=None) -> jax.Array:
        """Twin soft Q values [2, B] of team obs [B, N, O] and actions [B, N, D] (an inactive searcher's, by
        `active` [B, N], read as zero); dropout only with a key."""
        b = obs.shape[0]
        third = active if self.pooled else graph
        args = (obs.reshape(b, -1), masked_actions(actions, active).reshape(b, -1), third)
        if key_dropout is None:
            return self.critic.apply(critic_params, *args, True)
        return self.critic.apply(critic_params, *args, False, rngs={"dropout": key_dropout})


def make_networks(config: SACConfig, spec) -> Networks:
    """The actor and twin critic the config's variant asks for, for the observations of `spec`; on a family,
    the MHGAT critic leaves inactive searchers out of its graphs, and the MLP critic is the SetCritic."""
    family = config.family() is not None
    if config.use_graph:
        critic = GraphCritic(hidden=config.hidden, heads=config.heads, gat_features=config.gat_features,
                             dropout=config.dropout, masked=family, pooled=config.set_critic)  # fmt: skip
    else:
        critic = SetCritic(hidden=config.hidden) if family else MLPCritic(hidden=config.hidden)
    return Networks(make_actor(config, spec), Twin(critic), shares_actor(config), family and not config.use_graph)
