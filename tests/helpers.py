"""Helpers for building hand-made situations."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from uavsearch.env.core import reset


def state_with(params, key=0, **fields):
    """A reset state with some fields replaced (positions as lists are converted)."""
    _, state = RESET(jax.random.PRNGKey(key), params)
    fields = {k: jnp.asarray(v, dtype=getattr(state, k).dtype) for k, v in fields.items()}
    return state._replace(**fields)


def jitted():
    """(reset, step_env, step) jitted with params static."""
    from uavsearch.env.core import step, step_env

    return (
        jax.jit(reset, static_argnums=1),
        jax.jit(step_env, static_argnums=3),
        jax.jit(step, static_argnums=3),
    )


RESET, STEP_ENV, STEP = jitted()
