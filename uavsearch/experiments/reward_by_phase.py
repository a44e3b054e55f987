"""Where a policy's return comes from: the mean per-episode reward earned in each phase, and success.

    python -m uavsearch.experiments.reward_by_phase --policy runs/x --scenario S0 --evader evasive --episodes 200

A step's reward is attributed to the phase at the end of the step (as the reward itself is).
"""

from __future__ import annotations

import dataclasses
import json
from functools import partial

import jax
import jax.numpy as jnp
import tyro

from uavsearch.algorithms.registry import resolve
from uavsearch.algorithms.common.config import parse_env_set
from uavsearch.env.make import make
from uavsearch.env.state import PHASE_NAMES
from uavsearch.evaluation.rollout import _episode
from uavsearch.provenance import git_commit


@partial(jax.jit, static_argnums=(1, 2, 3))
def _split(key, policy, params, n):
    """Per-episode (reward per phase [E, 3], steps per phase [E, 3], success [E])."""

    def one(k):
        rec, (_, traj) = _episode(k, policy, params, True)
        phase = jax.nn.one_hot(traj.state.phase, 3)  # [T, 3]; rewards after the episode's end are 0
        alive = jnp.arange(params.max_steps) < rec.length
        return jnp.sum(phase * traj.reward[:, None], 0), jnp.sum(phase * alive[:, None], 0), rec.success

    return jax.vmap(one)(jax.random.split(key, n))


@dataclasses.dataclass(frozen=True)
class Args:
    """Where a policy's return comes from, phase by phase."""

    policy: str
    """policy name or run directory"""
    scenario: str = "S0"
    """scenario name S0-S5 or a .yaml/.json map file"""
    evader: str | None = None
    """evader strategy: random or evasive (default: the scenario's own)"""
    episodes: int = 200
    seed: int = 0
    env_set: tuple[str, ...] = ()
    """EnvParams changes KEY=VALUE, e.g. approach_reward=linear (rewards are counted under them)"""
    out: str | None = None
    """append the JSON line to this file"""


def main(argv=None) -> dict:
    """Print (and return) the split."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.reward_by_phase")
    params, policy = resolve(a.policy, make(a.scenario, a.evader, **parse_env_set(a.env_set or ())))
    reward, steps, success = _split(jax.random.PRNGKey(a.seed), policy, params, a.episodes)
    out = {"policy": a.policy, "episodes": a.episodes, "success_rate": float(success.mean()),
           "reward_per_episode": {PHASE_NAMES[i]: round(float(reward[:, i].mean()), 2) for i in range(3)},
           "steps_per_episode": {PHASE_NAMES[i]: round(float(steps[:, i].mean()), 1) for i in range(3)}}  # fmt: skip
    out["command"] = "python -m uavsearch.experiments.reward_by_phase " + " ".join(
        f"--{k.replace('_', '-')} {' '.join(v) if isinstance(v, (list, tuple)) else v}"
        for k, v in vars(a).items()
        if v is not None and v != () and k != "out"
    )
    out["commit"] = git_commit()
    print(json.dumps(out))
    if a.out:
        with open(a.out, "a") as f:
            f.write(json.dumps(out) + "\n")
    return out


if __name__ == "__main__":
    main()
