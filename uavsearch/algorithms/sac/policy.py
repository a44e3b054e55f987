"""A trained SAC-family actor as a `Policy`: deterministic (the flows' mode), normalised inputs, physical outputs.

A policy trained with N searchers runs in a scenario with another number M: searcher i uses
actor i mod N, and the environment must observe N - 1 teammates (`observed_teammates`) so that
observation sizes match; `for_scenario` sets that.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.algorithms.common.normalizer import RunningNorm
from uavsearch.algorithms.policy import Policy, stateless
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.sac.networks import make_networks
from uavsearch.env.dynamics import scale_actions


class ActorWeights(NamedTuple):
    """What acting needs: actor parameters ([N]-stacked unless shared) and the input statistics."""

    actor: Any
    norm: RunningNorm


@dataclasses.dataclass(frozen=True)
class SACPolicy:
    """Hashable builder weights -> Policy for a config and the environment it acts in."""

    config: SACConfig
    env_params: Any
    trained_agents: int
    deterministic: bool = True

    def __call__(self, weights: ActorWeights) -> Policy:
        """The team policy of these weights."""
        nets = make_networks(self.config)
        n = self.env_params.n_agents
        actor = weights.actor
        if not self.config.share_actor and n != self.trained_agents:
            idx = jnp.asarray(np.arange(n) % self.trained_agents)
            actor = jax.tree.map(lambda p: p[idx], actor)

        def act(key, obs):
            x = weights.norm(obs) if self.config.normalize_obs else obs
            dist = nets.dists(actor, x)
            a = dist.mode() if self.deterministic else dist.sample(key)[0]
            return scale_actions(a, self.env_params)

        return stateless(act)


def for_scenario(env_params, trained_agents: int):
    """Env parameters adjusted so a policy trained with `trained_agents` searchers can observe them."""
    if env_params.n_agents == trained_agents:
        return env_params
    return env_params.replace(observed_teammates=trained_agents - 1)
