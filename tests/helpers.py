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


def discs_by_brute_force(centres, radius: float = 200.0, n: int = 100, cell: float = 10.0):
    """[n, n] bool: the cells whose centre lies in some disc, tested cell by cell (rows are y)."""
    import numpy as np

    c = (np.arange(n) + 0.5) * cell
    x, y = np.meshgrid(c, c)
    out = np.zeros((n, n), bool)
    for p in np.asarray(centres, dtype=float):
        out |= (x - p[0]) ** 2 + (y - p[1]) ** 2 <= radius**2
    return out


def assert_learns_clearly_above_random(trainer, episodes: int = 500):
    """Train `trainer` for its config's steps from seed 0, then compare 500 evaluation episodes with random's.

    Clearly above: the 95% intervals of success do not overlap, the rate is at least five times
    random's plus 2 points, and collisions/departures are at least 50 points rarer.
    """
    import jax

    from uavsearch.algorithms.common.trainer import pure_train
    from uavsearch.policy import random_policy
    from uavsearch.evaluation.metrics import aggregate
    from uavsearch.evaluation.rollout import evaluate, evaluate_weights

    state, _ = jax.jit(pure_train(trainer, trainer.config.steps))(jax.random.PRNGKey(0))
    p = trainer.env_params
    learned = aggregate(evaluate_weights(jax.random.PRNGKey(7), trainer.policy, trainer.weights(state), p, episodes), p)
    rand = aggregate(evaluate(jax.random.PRNGKey(7), random_policy(p), p, episodes), p)
    assert learned["success_ci95"][0] > rand["success_ci95"][1], (learned, rand)
    assert learned["success_rate"] > 5 * rand["success_rate"] + 0.02, (learned, rand)
    assert learned["collision_departure_rate"] < rand["collision_departure_rate"] - 0.5, (learned, rand)


def leaves_equal(a, b) -> bool:
    """Bitwise equality of two pytrees."""
    import numpy as np

    return all(np.array_equal(np.asarray(x), np.asarray(y)) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)))


# the tiny config of every registered trainer (`registry.TINY_FIELDS`): 216 off-policy steps with a
# batch of 16 make 201 updates; MAPPO's 50 iterations of 80 steps make 50 x 2 epochs x 2 minibatches
# = 200 updates
TINY_BUDGET = {"mappo": (4000, 2000)}  # algo -> (steps, eval_every); others (216, 108)


def tiny_config(algo: str):
    """A registered algorithm's config at the tiny test size."""
    from uavsearch.algorithms.registry import TRAINERS, tiny_fields

    cls = TRAINERS[algo][0]
    steps, every = TINY_BUDGET.get(algo, (216, 108))
    return cls(algo=algo, steps=steps, eval_every=every, **tiny_fields(algo))


def tiny_trainer(algo: str):
    """The trainer of `tiny_config(algo)`."""
    from uavsearch.algorithms.registry import TRAINERS

    return TRAINERS[algo][1](tiny_config(algo))


def file_bytes(root) -> dict:
    """path -> bytes of every file under root: what a check that nothing was written compares."""
    return {p: p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}
