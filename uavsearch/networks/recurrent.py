"""The recurrent actor: a GRU core between the torso and the Gaussian heads, reset at each episode's start.

One searcher's step reads its observation, the action it took at the previous step (zero at a start) and the
episode-start flag; the carry is zeroed where the flag holds, before the step, so an episode never sees its
predecessor's memory, however the environment was reset (the collection's auto-reset included). The GRU is
flax's `nn.GRUCell`. The torso is the MLP or the entity torso (`networks/entity.py`), so a recurrent entity actor
still flies any team size with one set of weights: the carry is per searcher.

Shape legend: N searchers, H carry width (= hidden), O observation size, D = 2 action dimensions.
"""

from __future__ import annotations

from typing import NamedTuple

import flax.linen as nn
import jax
import jax.numpy as jnp

from uavsearch.networks.actors import ActionDist, TorsoActor, dense_heads, torso_features


class Memory(NamedTuple):
    """What a recurrent actor carries from one step to the next, for each searcher (leading axes allowed)."""

    h: jax.Array  # [..., H] the GRU's carry after the previous step
    prev_action: jax.Array  # [..., D] the previous step's action in [-1, 1] (zero at a start)
    start: jax.Array  # [...] bool: this step is its episode's first

    @staticmethod
    def fresh(lead: tuple[int, ...], hidden: int, action_dim: int = 2) -> "Memory":
        """The memory of a first step: zero carry and action, the start flag set."""
        return Memory(jnp.zeros(lead + (hidden,)), jnp.zeros(lead + (action_dim,)), jnp.ones(lead, bool))

    def after(self, h: jax.Array, action: jax.Array, done: jax.Array) -> "Memory":
        """The memory of the next step, given this step's carry h, action and whether its episode ended (done
        broadcast over the searchers: the next step is then a start)."""
        done = jnp.broadcast_to(done, self.start.shape)
        return Memory(h, jnp.where(done[..., None], 0.0, action), done)


class StartGRUCell(nn.GRUCell):
    """flax's GRUCell whose carry is zeroed where the step's start flag holds: inputs (x [..., I], start [...]).
    Its parameters are the plain cell's (checkpoints load either way)."""

    @nn.compact
    def __call__(self, carry: jax.Array, inputs: tuple[jax.Array, jax.Array]) -> tuple[jax.Array, jax.Array]:
        x, start = inputs
        return super().__call__(jnp.where(start[..., None], 0.0, carry), x)


class RecurrentActor(TorsoActor):
    """torso(obs) ++ previous action ++ start flag -> GRU (width hidden) -> FC_u, FC_sigma: (carry, ActionDist).

    One step: obs [..., O], memory leaves [..., *] -> (carry [..., H], ActionDist [..., D]). With sequence=True a
    stored sequence, time first: obs [L, ..., O], memory leaves [L, ..., *] (its carry read at step 0 only, every
    later one recomputed, zeroed where a start flag holds) -> (carries [L, ..., H], ActionDist [L, ..., D]). The
    torso and the heads then run on all L steps at once and only the cell is scanned (`nn.scan`): the same
    numbers as L single steps, without L small torso passes in a loop.
    """

    @nn.compact
    def __call__(self, obs: jax.Array, memory: Memory, sequence: bool = False) -> tuple[jax.Array, ActionDist]:
        features = torso_features(self, obs)
        x = jnp.concatenate([features, memory.prev_action, memory.start[..., None].astype(features.dtype)], -1)
        if sequence:
            cell = nn.scan(StartGRUCell, variable_broadcast="params", split_rngs={"params": False})
            _, h = cell(self.hidden, name="core")(memory.h[0], (x, memory.start))
        else:
            h, _ = StartGRUCell(self.hidden, name="core")(memory.h, (x, memory.start))
        mean, log_std = dense_heads(h, {"fc_u": self.action_dim, "fc_sigma": self.action_dim})
        return h, ActionDist.gaussian(mean, log_std)
