"""Digests of environment rollouts, heuristic episodes and short trainings, to hold refactors to bitwise equality.

`python -m tests.bitwise --record` writes tests/data/bitwise.json from the code as it is;
`tests/test_bitwise.py` recomputes every digest and compares. A digest is the SHA-256 of every
leaf's dtype, shape and bytes, in pytree order. What a recorded change was meant to alter (the
replay's graph leaves for critics that do not read them, the disappearance-time split) is left
out of the digests: the replay is digested by its transition fields, episode records without
their loss-time field.
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import sys

import jax
import jax.numpy as jnp
import numpy as np

PATH = pathlib.Path(__file__).parent / "data" / "bitwise.json"
ENV_CASES = (("S0", "evasive"), ("S0", "random"), ("S1", "evasive"), ("S2", "random"), ("S3", "evasive"),
             ("S4", "random"), ("S5", "evasive"))  # fmt: skip
HEURISTIC_CASES = (("S0", "evasive"), ("S4", "random"), ("S5", "evasive"))
ENV_STEPS, ENV_COUNT, EPISODES = 300, 4, 32


def digest(tree) -> str:
    """SHA-256 of a pytree's leaves (dtype, shape and bytes of each, in order)."""
    h = hashlib.sha256()
    for leaf in jax.tree.leaves(tree):
        x = np.asarray(leaf)
        h.update(f"{x.dtype}{x.shape}".encode())
        h.update(np.ascontiguousarray(x).tobytes())
    return h.hexdigest()


def env_rollout(scenario: str, evader: str):
    """Everything `step` returns over ENV_STEPS vmapped auto-resetting steps with uniform random actions."""
    from uavsearch.env import make, reset, step

    params = make(scenario, evader)
    bound = jnp.array([params.accel_max, params.turn_rate_max])

    def run(key):
        k_reset, k_run = jax.random.split(key)
        _, state = jax.vmap(reset, in_axes=(0, None))(jax.random.split(k_reset, ENV_COUNT), params)

        def body(s, k):
            k_act, k_env = jax.random.split(k)
            act = jax.random.uniform(k_act, (ENV_COUNT, params.n_agents, 2), minval=-1.0, maxval=1.0) * bound
            out = jax.vmap(step, in_axes=(0, 0, 0, None))(jax.random.split(k_env, ENV_COUNT), s, act, params)
            return out[1], out

        return jax.lax.scan(body, state, jax.random.split(k_run, ENV_STEPS))

    return jax.jit(run)(jax.random.PRNGKey(11))


def heuristic_episodes(scenario: str, evader: str):
    """The heuristic's episode records (without the loss-time field) on EPISODES episodes."""
    from uavsearch.algorithms.heuristic.policy import make_heuristic
    from uavsearch.env import make
    from uavsearch.evaluation.rollout import evaluate

    params = make(scenario, evader)
    rec = evaluate(jax.random.PRNGKey(3), make_heuristic(params), params, EPISODES)
    return {k: v for k, v in rec._asdict().items() if k in ("ret", "success", "collision", "departure", "length",
                                                            "first_seen", "losses")}  # fmt: skip


def training(algo: str):
    """(state without the replay, the replay's transition fields, metrics) of the tiny config's pure train."""
    from tests.helpers import tiny_trainer
    from uavsearch.algorithms.common.trainer import pure_train

    trainer = tiny_trainer(algo)
    state, metrics = jax.jit(pure_train(trainer, trainer.config.steps))(jax.random.PRNGKey(0))
    replay = None
    if hasattr(state, "replay"):
        exp = state.replay.experience
        replay = (exp.obs, exp.action, exp.reward, exp.terminated, exp.next_obs)
        state = state._replace(replay=None)
    return state, replay, dict(sorted(metrics.items()))


def all_digests() -> dict:
    """Every digest, keyed by case."""
    from uavsearch.algorithms.registry import ALGORITHMS

    out = {}
    for scenario, evader in ENV_CASES:
        out[f"env/{scenario}/{evader}"] = digest(env_rollout(scenario, evader))
    for scenario, evader in HEURISTIC_CASES:
        out[f"heuristic/{scenario}/{evader}"] = digest(heuristic_episodes(scenario, evader))
    for algo in ALGORITHMS:
        state, replay, metrics = training(algo)
        out[f"train/{algo}/state"] = digest(state)
        out[f"train/{algo}/replay"] = digest(replay)
        out[f"train/{algo}/metrics"] = digest(metrics)
    return out


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        raise SystemExit("usage: python -m tests.bitwise --record")
    from uavsearch.provenance import git_commit

    PATH.parent.mkdir(exist_ok=True)
    PATH.write_text(json.dumps({"commit": git_commit(), "digests": all_digests()}, indent=2) + "\n")
    print(f"wrote {PATH}")
