"""One actor per searcher (or one shared), applied to the whole team with a single vmap, and its Policy.

Per-searcher parameters are stacked on a leading [N] axis. An actor module maps one searcher's
observation [..., O] to an object with `mode()` (the deterministic action in [-1, 1]^2) and
`sample(key) -> (action, log-density)`. A policy trained with N searchers runs with another number
M: searcher i uses actor i mod N and observes N - 1 teammates (`for_scenario`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.algorithms.common.normalizer import RunningNorm
from uavsearch.networks.recurrent import Memory
from uavsearch.policy import Policy, stateless
from uavsearch.env.dynamics import scale_actions


class ActorWeights(NamedTuple):
    """What acting needs: actor parameters ([N]-stacked unless shared) and the input statistics."""

    actor: Any
    norm: RunningNorm


def init_actors(module, key: jax.Array, obs: jax.Array, shared: bool, memory=None):
    """Actor parameters for a team observation obs [N, O] (and a recurrent actor's Memory with leaves [N, ...]):
    one set, or N stacked."""
    args = (obs,) if memory is None else (obs, memory)
    if shared:
        return module.init(key, *jax.tree.map(lambda x: x[0], args))
    return jax.vmap(module.init)(jax.random.split(key, obs.shape[0]), *args)


def apply_actors(module, params, obs: jax.Array, shared: bool, agent_major: bool = False):
    """Every searcher's actor output for obs [..., N, O]: fields [..., N, ...], or [N, ..., ...] when
    `agent_major` (the layout of the actors' batched products, which saves a transposed copy)."""
    axis = obs.ndim - 2
    out_axis = 0 if agent_major else axis
    return jax.vmap(module.apply, in_axes=(None if shared else 0, axis), out_axes=out_axis)(params, obs)


def apply_recurrent(module, params, obs: jax.Array, memory, shared: bool, sequence: bool = False):
    """Every searcher's recurrent actor step for obs [..., N, O] and its Memory (leaves [..., N, ...]): (carries
    [..., N, H], ActionDist with fields [..., N, ...]); with sequence=True stored sequences, time first (obs
    [L, ..., N, O]) (`networks/recurrent.py`)."""
    axis = obs.ndim - 2
    apply = lambda p, o, m: module.apply(p, o, m, sequence=sequence)  # noqa: E731
    return jax.vmap(apply, in_axes=(None if shared else 0, axis, axis), out_axes=axis)(params, obs, memory)


def masked_actions(actions: jax.Array, active) -> jax.Array:
    """Team actions [..., N, D] with an inactive searcher's zero (`active` [..., N], None: all active): what the
    centralised critics read, since an inactive searcher's action moves nothing."""
    return actions if active is None else jnp.where(active[..., None], actions, 0.0)


def flies_any_team(config) -> bool:
    """Whether the actor reads any number of teammates with the same weights (the entity actor)."""
    return getattr(config, "actor", "mlp") == "entity"


def has_memory(config) -> bool:
    """Whether the actor is recurrent (`memory="gru"`, MAPPO): it carries a Memory from step to step."""
    return getattr(config, "memory", "none") == "gru"


def shares_actor(config) -> bool:
    """Whether one set of actor weights flies every searcher: `share_actor`, or an entity actor (always shared)."""
    return config.share_actor or flies_any_team(config)


def normalises_actor_inputs(config) -> bool:
    """Whether the actors read running-normalised observations: an entity actor reads them as they are (its
    teammate blocks of zeros mark absent teammates, `networks/entity.py`)."""
    return config.normalize_obs and not flies_any_team(config)


@dataclasses.dataclass(frozen=True)
class TeamPolicy:
    """Hashable builder weights -> Policy: normalised inputs, the actors' mode, physical outputs.

    `make_actor(config, params)` builds the actor module for the observations of `params` (an Env, EnvParams or
    spec); config needs `share_actor` and `normalize_obs`.
    """

    make_actor: Callable
    config: Any
    env_params: Any
    trained_agents: int

    def __call__(self, weights: ActorWeights) -> Policy:
        """The team policy of these weights."""
        module, shared = self.make_actor(self.config, self.env_params), shares_actor(self.config)
        n = self.env_params.n_agents
        actor = weights.actor
        if not shared and n != self.trained_agents:
            idx = jnp.asarray(np.arange(n) % self.trained_agents)
            actor = jax.tree.map(lambda p: p[idx], actor)

        def inputs(obs):
            return weights.norm(obs) if normalises_actor_inputs(self.config) else obs

        if has_memory(self.config):  # the carry: each searcher's Memory, fresh at the episode's start
            def init(key):
                return Memory.fresh((n,), self.config.hidden)

            def act_recurrent(key, obs, memory):
                h, dist = apply_recurrent(module, actor, inputs(obs), memory, shared)
                a = dist.mode()
                return scale_actions(a, self.env_params), memory.after(h, a, jnp.zeros((), bool))

            return Policy(init, act_recurrent)

        def act(key, obs):
            return scale_actions(apply_actors(module, actor, inputs(obs), shared).mode(), self.env_params)

        return stateless(act)

    def for_params(self, env_params) -> "TeamPolicy":
        """The same builder acting in other (compatible) env parameters."""
        return dataclasses.replace(self, env_params=env_params)

    def world_builder(self) -> "InWorld":
        """A hashable builder (weights, env) -> Policy that holds no world (nor the config's): one compiled
        rollout per spec and algorithm config."""
        return InWorld(dataclasses.replace(self, env_params=None, config=self.config.without_world()))


@dataclasses.dataclass(frozen=True)
class InWorld:
    """(weights, env) -> the team policy of these weights acting in `env` (an Env whose world may be
    traced). Equal for equal teams, so a jit keyed on it compiles once per config; a bound method
    would not do: it compares its object by identity."""

    team: TeamPolicy

    def __call__(self, weights: ActorWeights, env) -> Policy:
        """The policy."""
        return self.team.for_params(env)(weights)


def for_scenario(env_params, trained_agents: int, any_team: bool = False):
    """Env parameters adjusted so a policy trained with `trained_agents` searchers can observe them: each searcher
    sees as many teammates as in training, or with `any_team` (an entity actor: `flies_any_team`) all of them."""
    if any_team:
        return env_params.replace(observed_teammates=env_params.n_agents - 1)
    if env_params.n_agents == trained_agents:
        return env_params
    return env_params.replace(observed_teammates=trained_agents - 1)


def masked_mean(x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """The mean of x over the entries where mask holds (mask None: all of them)."""
    if mask is None:
        return jnp.mean(x)
    return jnp.sum(jnp.where(mask, x, 0.0)) / jnp.maximum(jnp.sum(mask), 1)
