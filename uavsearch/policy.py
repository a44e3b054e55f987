"""The policy interface shared by every controller (heuristic, random and learned) and evaluator.

A policy acts for the whole team at once: observations [N, O] -> physical actions [N, 2]
(a_v in m/s^2, a_theta in rad/s). The simple form is a pure function `policy(key, obs)`;
a policy that needs memory carries a pytree from `init` through `act`. `stateless` turns the
simple form into the full one, so the evaluator handles both the same way.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp

Carry = Any


class Policy(NamedTuple):
    """init(key) -> carry; act(key, obs [N, O], carry) -> (actions [N, 2], carry)."""

    init: Callable[[jax.Array], Carry]
    act: Callable[[jax.Array, jax.Array, Carry], tuple[jax.Array, Carry]]


def stateless(fn: Callable[[jax.Array, jax.Array], jax.Array]) -> Policy:
    """Wrap `fn(key, obs) -> actions` as a Policy with an empty carry."""
    return Policy(init=lambda key: (), act=lambda key, obs, carry: (fn(key, obs), carry))


def random_policy(params) -> Policy:
    """Uniform random actions within the bounds of Table 1."""
    bound = jnp.array([params.accel_max, params.turn_rate_max], dtype=jnp.float32)

    def act(key, obs):
        return jax.random.uniform(key, (obs.shape[0], 2), minval=-1.0, maxval=1.0) * bound

    return stateless(act)
