"""Where policies fail in a family of worlds: outcomes by team size, obstacle count and evader.

    python -m uavsearch.experiments.family_breakdown --policies heuristic=heuristic \
        mappo=results/x/report_s0 mappo=results/x/report_s1 --episodes 1000 --out results/y

Every policy flies the same episodes, each in its own world of the split (`--family`, family:train by default:
fresh training draws, so that the held-out family:test stays untouched while settings are chosen). Each
episode ends in exactly one of five outcomes: success; a collision or departure; a timeout before the evader
(or a target) was ever seen; a timeout with the evader lost (the team in the focused phase); any other
timeout (found and in view, the monitoring unfinished). The outcomes are counted over every episode and over
the episodes of each world's team size, obstacle count (in bins) and evader, read from the world itself.
A label given to several policies (seeds) gets mean ± sd over them. Writes metrics.json (the counts of
every group and policy, with the command, commit, machine and wall-clock) and table.md.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import tyro

from uavsearch.experiments.labelled import LabelledPolicies, cell, parse, write
from uavsearch.provenance import git_commit

OUTCOMES = ("success", "collision_departure", "never_found", "lost_at_end", "other_timeout")
HEADS = ("success %", "collision departure %", "never found %", "lost at the end %", "other timeout %")
OBSTACLE_BINS = ((0, 4), (5, 9), (10, 14), (15, 19), (20, 25))


def outcomes(per_episode: dict[str, np.ndarray]) -> np.ndarray:
    """[E] the index into OUTCOMES of each episode's outcome, from `metrics.per_episode`'s arrays."""
    success, failed = per_episode["success"], per_episode["collision_departure"]
    timeout = ~success & ~failed
    never = timeout & ~per_episode["found"]
    lost = timeout & per_episode["found"] & per_episode["ended_lost"]
    return np.select([success, failed, never, lost], [0, 1, 2, 3], 4)


def world_groups(envs) -> dict[str, np.ndarray]:
    """{grouping: [E] group label of each episode's world} of worlds with a leading [E] axis."""
    w = envs.world
    team = np.asarray(w.active).sum(-1)
    count = np.asarray(w.obstacle_valid).sum(-1)
    bins = np.full(count.shape, "", dtype=object)
    for lo, hi in OBSTACLE_BINS:
        bins[(count >= lo) & (count <= hi)] = f"{lo}-{hi}"
    evasive = np.broadcast_to(np.asarray(w.evasive), team.shape)
    return {"team": np.asarray([f"{n} searchers" for n in team], dtype=object), "obstacles": bins,
            "evader": np.where(evasive, "evasive", "random").astype(object)}  # fmt: skip


def counts(kinds: np.ndarray, groups: dict[str, np.ndarray]) -> dict[str, dict[str, list[int]]]:
    """{grouping: {group: [count of each outcome]}}, with grouping 'all' holding every episode."""
    every = {"all": np.full(kinds.shape, "every world", dtype=object), **groups}
    out: dict[str, dict[str, list[int]]] = {}
    for grouping, labels in every.items():
        out[grouping] = {g: np.bincount(kinds[labels == g], minlength=len(OUTCOMES)).tolist()
                         for g in sorted(set(labels.tolist()), key=_order)}  # fmt: skip
    return out


def _order(group: str):
    """Groups in their natural order: by the leading number where there is one, else by name."""
    head = group.split(" ")[0].split("-")[0]
    return (0, int(head), group) if head.isdigit() else (1, 0, group)


def breakdown(policy: str, name: str, episodes: int, seed: int) -> dict:
    """{grouping: {group: outcome counts}} of one policy in a family's split (`name`, e.g. family:train)."""
    import jax

    from uavsearch.env import worlds
    from uavsearch.episodes import worlds_of
    from uavsearch.evaluation.metrics import per_episode
    from uavsearch.evaluation.rollout import evaluate_many, family_worlds

    family, split = worlds.parse(name)
    (_, params, build, weights), = worlds_of(policy, [name], None)
    key = jax.random.PRNGKey(seed)
    envs = family_worlds(key, family, split, params, episodes)
    rec = evaluate_many(key, build, weights, envs, episodes)  # the episodes `evaluate --scenario` flies
    return counts(outcomes(per_episode(rec, params)), world_groups(envs))


def tables(results: dict[str, list[dict]]) -> str:
    """One markdown table per grouping: a row per group and label, the share of each outcome."""
    first = next(iter(results.values()))[0]
    lines = []
    for grouping, groups in first.items():
        lines += [f"**{grouping}**", "", f"| {grouping} | policy | episodes | {' | '.join(HEADS)} |",
                  "|---" * (len(HEADS) + 3) + "|"]  # fmt: skip
        for group in groups:
            for label, runs in results.items():
                rows = [r[grouping][group] for r in runs]
                shares = [[c / sum(row) for c in row] for row in rows]
                cells = [cell([s[i] for s in shares], 100.0) for i in range(len(OUTCOMES))]
                lines.append(f"| {group} | {label} ({len(runs)}) | {sum(rows[0])} | {' | '.join(cells)} |")
        lines.append("")
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True)
class Args(LabelledPolicies):
    """Outcomes of policies by world attribute in a family of worlds."""

    family: str = "family:train"
    """the family's split (family:train: fresh training draws; family:test is the held-out split)"""
    episodes: int = 1000
    """episodes (one world each) per policy"""
    seed: int = 0
    """seed of the episodes and their worlds (the same for every policy)"""


def main(argv: list[str] | None = None) -> None:
    a = tyro.cli(Args, args=argv)
    from uavsearch.env import worlds

    if worlds.parse(a.family) is None:
        raise SystemExit(f"family={a.family!r} is not a family's split; valid: family:train, family:test, "
                         "family-static:train, family-static:test")  # fmt: skip
    if a.episodes < 1:
        raise SystemExit(f"episodes={a.episodes} must be at least 1")
    t0, commit = time.perf_counter(), git_commit()  # the code that runs is the code at the start
    named = parse(a.policies)
    results: dict[str, list[dict]] = {}
    for label, policy in named:
        results.setdefault(label, []).append(breakdown(policy, a.family, a.episodes, a.seed))
    meta = {"commit": commit, "wall_clock_s": round(time.perf_counter() - t0, 1), "episodes": a.episodes,
            "seed": a.seed, "family": a.family, "outcomes": list(OUTCOMES),
            "policies": [f"{label}={policy}" for label, policy in named]}  # fmt: skip
    note = (f"{a.episodes} episodes of {a.family}, one world each, seed {a.seed}, the same for every policy; "
            f"shares of each outcome in percent, mean ± sd over the policies of a label (their count in brackets).")
    write(a.out, "uavsearch.experiments.family_breakdown", argv, {"counts": results}, meta, tables(results), note)


if __name__ == "__main__":
    main()
