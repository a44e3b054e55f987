"""Digests of environment rollouts, heuristic episodes and short trainings, to hold refactors to bitwise equality.

`python -m tests.bitwise --record` writes tests/data/bitwise.json from the code as it is;
`tests/test_bitwise.py` recomputes every digest and compares. A digest is the SHA-256 of every
leaf's dtype, shape and bytes, in pytree order, at today's defaults: a change of the defaults is a
re-recording, with the reason in the commit.

XLA compiles for the CPU it runs on, so the rounding of a training or an episode (its dots and
reductions) differs between CPUs with other vector units, at the same code. The file holds the
machine that recorded it (`host`, by `host_key()`) with its digests and the shipped policies' success
on their reports' episodes, and, under `hosts`, those of other machines recorded at the same code.
`recorded()` gives this machine's; on a machine with no entry only the environment rollouts
(the same on every machine recorded so far) are checked, and the rest is skipped saying how to
record an entry: `python -m tests.bitwise --record` makes this machine the reference with its numbers
at the code as it is, and keeps of the other machines' entries the numbers this machine computes
unchanged (the same program gives each CPU its own old bits; a changed one is dropped there until that
machine records again); `--record-host` adds this machine's.
"""

from __future__ import annotations

import hashlib
import json
import pathlib
import sys
import tempfile

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.compiled import host_key

PATH = pathlib.Path(__file__).parent / "data" / "bitwise.json"
# the preset, random obstacles with the random evader, a fourth searcher, the static-targets task
ENV_CASES = (("S0", "evasive"), ("S3", "random"), ("S4", "random"), ("S5", "evasive"))
HEURISTIC_CASES = (("S0", "evasive"), ("S4", "random"))
ENV_STEPS, ENV_COUNT, EPISODES = 300, 4, 32


# digests that every machine recorded so far computes alike (no dots, no reassociated reductions)
MACHINE_FREE = ("env/",)


def recorded() -> dict:
    """{"digests": ..., "pretrained_success": ...} recorded for this machine; on a machine without an
    entry the reference's machine-free digests and no exact successes (None)."""
    data = json.loads(PATH.read_text())
    if data.get("host") == host_key():
        return {"digests": data["digests"], "pretrained_success": data.get("pretrained_success")}
    host = data.get("hosts", {}).get(host_key())
    if host is not None:
        return host
    return {"digests": {k: v for k, v in data["digests"].items() if k.startswith(MACHINE_FREE)},
            "pretrained_success": None}  # fmt: skip


def expect(key: str) -> str:
    """The digest recorded for `key` on this machine, or a pytest skip saying why there is none."""
    import pytest

    digests = recorded()["digests"]
    if key not in digests:
        pytest.skip(f"{key}: XLA rounds it for the CPU it runs on and this machine ({host_key()}) has no entry; "
                    f"record one with `python -m tests.bitwise --record-host`")  # fmt: skip
    return digests[key]


def pretrained_success() -> dict:
    """The success rate of every shipped policy on its report's episodes, evaluated here."""
    from uavsearch.algorithms import pretrained
    from uavsearch.episodes import evaluate_policy

    out = {}
    for name in pretrained.names():
        r = pretrained.reported(name)
        out[name] = evaluate_policy(pretrained.PREFIX + name, r["scenario"], r["evader"], r["episodes"], r["seed"])[0]["success_rate"]
    return out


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
    """The heuristic's episode records on EPISODES episodes."""
    from uavsearch.algorithms.heuristic.policy import make_heuristic
    from uavsearch.env import make
    from uavsearch.evaluation.rollout import evaluate

    params = make(scenario, evader)
    rec = evaluate(jax.random.PRNGKey(3), make_heuristic(params), params, EPISODES)
    return rec


def training(algo: str, run_dir):
    """(state without its replay, the replay, the logged metrics without timings)
    of the tiny config trained from seed 0 by the run loop into run_dir (two chunks, each evaluated)."""
    from tests.helpers import tiny_trainer
    from uavsearch.algorithms.common.logger import read
    from uavsearch.algorithms.common.runner import train_run

    trainer = tiny_trainer(algo)
    train_run(trainer, run_dir, 0, progress=False, tensorboard=False)
    return training_digests(trainer, run_dir, read(run_dir))


def training_digests(trainer, run_dir, records) -> dict:
    """The three digests of a finished tiny run in run_dir (records: its metrics.jsonl rows)."""
    from uavsearch.algorithms.common.runner import load_state

    from uavsearch.algorithms.common.checkpoint import saved_tree

    state, _ = load_state(pathlib.Path(run_dir), trainer, 0)
    replay = getattr(state, "replay", None)
    state = saved_tree(state)  # the world is the trainer's own, not a result
    rows = [{k: v for k, v in sorted(r.items()) if k != "train/steps_per_s"} for r in records]
    return {"state": digest(state), "replay": digest(replay), "metrics": hashlib.sha256(json.dumps(rows).encode()).hexdigest()}


def all_digests() -> dict:
    """Every digest, keyed by case."""
    from uavsearch.algorithms.registry import ALGORITHMS

    out = {}
    for scenario, evader in ENV_CASES:
        out[f"env/{scenario}/{evader}"] = digest(env_rollout(scenario, evader))
    for scenario, evader in HEURISTIC_CASES:
        out[f"heuristic/{scenario}/{evader}"] = digest(heuristic_episodes(scenario, evader))
    with tempfile.TemporaryDirectory() as tmp:
        for algo in ALGORITHMS:
            for k, v in training(algo, pathlib.Path(tmp) / algo).items():
                out[f"train/{algo}/{k}"] = v
    return out


def others_kept(data: dict, entry: dict) -> dict:
    """The other machines' entries of `data` (the reference's among them) with only the numbers that this
    machine's new `entry` leaves as this machine had them."""
    here = recorded() if data else {"digests": {}, "pretrained_success": None}
    others = dict(data.get("hosts", {}))
    if data.get("host") not in (None, host_key()):
        others[data["host"]] = {k: data.get(k) for k in ("commit", "digests", "pretrained_success")}
    others.pop(host_key(), None)
    same = {k for k, v in entry["digests"].items() if here["digests"].get(k) == v}
    succ = {k for k, v in (entry["pretrained_success"] or {}).items() if (here["pretrained_success"] or {}).get(k) == v}
    return {h: {"commit": e["commit"], "digests": {k: v for k, v in e["digests"].items() if k in same},
                "pretrained_success": {k: v for k, v in (e["pretrained_success"] or {}).items() if k in succ}}
            for h, e in others.items()}  # fmt: skip


if __name__ == "__main__":
    if sys.argv[1:] not in (["--record"], ["--record-host"]):
        raise SystemExit("usage: python -m tests.bitwise --record | --record-host")
    from uavsearch.provenance import git_commit

    data = json.loads(PATH.read_text()) if PATH.exists() else {}
    entry = {"commit": git_commit(), "digests": all_digests(), "pretrained_success": pretrained_success()}
    if sys.argv[1:] == ["--record"]:
        data = {"host": host_key(), **entry, "hosts": others_kept(data, entry)}
    else:
        data.setdefault("hosts", {})[host_key()] = entry
    PATH.parent.mkdir(exist_ok=True)
    PATH.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {PATH} ({host_key()})")
