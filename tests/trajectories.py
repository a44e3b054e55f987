"""Recorded episodes of the heuristic and of a shipped policy on S0-S5, to hold the environment's refactors
to the same episodes.

`python -m tests.trajectories --record` writes tests/data/trajectories.npz (and its .json: the commit,
the machine and the cases) from the code as it is (the committed data: commit b57a243, before worlds
became data, each case then one program with its parameters static and a learned policy's weights an
argument); `tests/env/test_trajectories.py` replays every case
and compares positions, phases and outcomes. Each case is EPISODES episodes from one seed, recorded
step by step (a finished episode's steps repeat its last state).
"""

from __future__ import annotations

import json
import pathlib
import sys

import jax
import numpy as np

PATH = pathlib.Path(__file__).parent / "data" / "trajectories.npz"
SCENARIOS = ("S0", "S1", "S2", "S3", "S4", "S5")
# (policy, evader): the heuristic against both evaders, a shipped learner against the one it was trained on
POLICIES = (("heuristic", "evasive"), ("heuristic", "random"), ("pretrained:ngasac-evasive", "evasive"))
EPISODES, SEED = 8, 5
OUTCOMES = ("success", "collision", "departure", "length", "first_seen", "losses")


def cases():
    """Every (policy, scenario, evader) recorded."""
    return [(p, s, e) for p, e in POLICIES for s in SCENARIOS]


def case_key(policy: str, scenario: str, evader: str) -> str:
    """The npz key prefix of a case."""
    return f"{policy}/{scenario}/{evader}"


def episodes(policy: str, scenario: str, evader: str, spec=None) -> dict:
    """{pos [E, T, N, 2], target_pos [E, T, K, 2], phase [E, T], done [E, T], and OUTCOMES [E]} of a case, as
    `evaluate` runs it (the policy built inside the program, the world traced), in `spec` (the world's own if None);
    positions of the world's own searchers, not of a larger spec's parked slots."""
    from uavsearch.algorithms.registry import resolve_builder
    from uavsearch.env.make import make
    from uavsearch.env.world import bind
    from uavsearch.evaluation.rollout import record_in

    params, build, weights = resolve_builder(policy, make(scenario, evader))
    rec, (_, traj) = record_in(jax.random.PRNGKey(SEED), build, weights, bind(params, spec), EPISODES)
    out = {"pos": traj.state.pos[:, :, : params.n_agents], "target_pos": traj.state.target_pos,
           "phase": traj.state.phase, "done": traj.done}  # fmt: skip
    out.update({k: getattr(rec, k) for k in OUTCOMES})
    return {k: np.asarray(v) for k, v in out.items()}


def load() -> dict:
    """The recorded arrays, keyed 'CASE/FIELD'."""
    with np.load(PATH) as data:
        return dict(data)


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        raise SystemExit("usage: python -m tests.trajectories --record")
    from uavsearch.compiled import host_key
    from uavsearch.provenance import git_commit

    arrays = {}
    for policy, scenario, evader in cases():
        for field, value in episodes(policy, scenario, evader).items():
            arrays[f"{case_key(policy, scenario, evader)}/{field}"] = value
        print(case_key(policy, scenario, evader), flush=True)
    np.savez_compressed(PATH, **arrays)
    meta = {"commit": git_commit(), "host": host_key(), "episodes": EPISODES, "seed": SEED, "cases": cases()}
    PATH.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")
    print(f"wrote {PATH}")
