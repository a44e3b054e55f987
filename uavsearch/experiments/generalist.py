"""Policies across worlds and team sizes: the six metrics on S0-S5, a family's held-out worlds and S0 with 2-6
searchers, a table per metric with one row per policy label (mean ± sd over the policies given that label).

    python -m uavsearch.experiments.generalist --policies entity=runs/e/seed_0:step_290000 entity=runs/e/seed_1:best \
        mlp=runs/m/seed_0:best --worlds S0 S1 S2 S3 S4 S5 --teams 2 3 4 5 6 --episodes 1000 --out results/x

Every world is evaluated zero-shot with the same episodes for every policy (`episodes.evaluate_worlds`,
compiling the rollout once per spec). `--family family:test` adds the held-out worlds of the family: their
success over all episodes, and the mean over the worst tenth of the worlds (each world's success over its
episodes, episode i flying world i mod 100); leave it out while screening, so that no setting is chosen
on the worlds a final table reports. Team size n flies S0 with the first n of S0's and S4's clustered starts
continued in the same 20 m grid. Writes metrics.json (every metric of every world and policy, with the
command, commit, machine and wall-clock, and each policy's own commit, machine, libraries and seconds) and
table.md.

`--reuse DIR` takes a policy from an earlier table instead of flying it again, so that a row can be added to a
long table: only where DIR flew the same policy with the same episodes, seed and evader, every column asked for,
on this machine with these library versions (a last-bit change of the numerics can move a fixed-start world's
reading; docs/results.md), at a commit whose package and policy files are those of today (committed, unchanged
since). The row keeps the commit it was flown at.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time

import numpy as np
import tyro

from uavsearch.experiments.labelled import LabelledPolicies, cell, parse, write
from uavsearch.provenance import PACKAGE_DIR, git_commit, stamp, unchanged_since

FIGURES = [("success %", "success_rate", 100.0), ("collision departure %", "collision_departure_rate", 100.0),
           ("task time s", "task_time_mean", 1.0), ("search time s", "search_time_mean", 1.0),
           ("disappearance time s", "disappearance_time_mean", 1.0), ("losses per found episode", "losses_per_found_episode", 1.0),
           ("focused time s", "focused_time_mean", 1.0)]  # fmt: skip


def team_starts(n: int) -> tuple[tuple[float, float], ...]:
    """The starts of n searchers: S0's three and S4's four, continued in their 20 m grid."""
    return tuple((80.0 + 20.0 * (i // 2), 80.0 + 20.0 * (i % 2)) for i in range(n))


def worst_decile(success: np.ndarray, n_worlds: int) -> tuple[float, list[float]]:
    """(mean success of the worst tenth of the worlds, each world's success) of episodes [E] that flew world
    i mod n_worlds (E a multiple of n_worlds)."""
    if success.size % n_worlds:
        raise ValueError(f"episodes={success.size} must be a multiple of the split's {n_worlds} worlds")
    per_world = success.reshape(-1, n_worlds).mean(0)
    worst = np.sort(per_world)[: max(1, n_worlds // 10)]
    return float(worst.mean()), per_world.tolist()


def family_metrics(policy: str, name: str, episodes: int, seed: int) -> dict:
    """The metrics of a family's held-out split, with its worst-decile success."""
    from uavsearch.env import worlds
    from uavsearch.episodes import family_records, worlds_of
    from uavsearch.evaluation.metrics import aggregate

    (_, params, build, weights), = worlds_of(policy, [name], None)
    rec = family_records(name, params, build, weights, episodes, seed)
    worst, per_world = worst_decile(np.asarray(rec.success, np.float64), worlds.TEST_WORLDS)
    return {**aggregate(rec, params), "evader": "either", "worst_decile_success": worst, "world_success": per_world}


def evaluate_policy_everywhere(policy: str, worlds: tuple[str, ...], family: tuple[str, ...], teams: tuple[int, ...],
                               evader: str | None, episodes: int, seed: int) -> dict:  # fmt: skip
    """{column: metrics} of one policy: each world, each family split, S0 with each team size."""
    from uavsearch.episodes import evaluate_policy, evaluate_worlds

    out, _ = evaluate_worlds(policy, worlds, evader, episodes, seed) if worlds else ({}, None)
    for name in family:
        out[name] = family_metrics(policy, name, episodes, seed)
    for n in teams:  # a team a fixed-slot policy cannot fly is named, not flown
        try:
            out[f"S0 n={n}"], _ = evaluate_policy(policy, "S0", evader, episodes, seed, starts=team_starts(n))
        except ValueError as e:
            out[f"S0 n={n}"] = {"error": str(e)}
    return out


def earlier_rows(where: str, episodes: int, seed: int, evader: str | None) -> dict[str, tuple[dict, dict]]:
    """{policy: (its columns, its provenance)} of an earlier table under `where` flown with these episodes, seed
    and evader ({} where they differ); a table written before rows kept their own provenance gives each its
    table's commit, machine and libraries (none recorded: never reused)."""
    path = pathlib.Path(where) / "metrics.json"
    if not path.is_file():
        raise SystemExit(f"reuse={where!r} holds no metrics.json of an earlier table")
    data = json.loads(path.read_text())
    meta = data["meta"]
    if (meta["episodes"], meta["seed"], meta.get("evader")) != (episodes, seed, evader):
        return {}
    rows = meta.get("rows") or [{"policy": p, "commit": meta["commit"], "machine": meta.get("machine"),
                                 "libraries": meta.get("libraries")} for p in meta["policies"]]  # fmt: skip
    order: dict[str, int] = {}
    out = {}
    for row in rows:
        label, policy = parse((row["policy"],))[0]
        i = order[label] = order.get(label, -1) + 1
        out[policy] = (data["results"][label][i], row)
    return out


def reusable(policy: str, found: tuple[dict, dict] | None, columns: list[str], here: dict) -> bool:
    """Whether an earlier policy's (columns, provenance) has every column, flown on this machine and libraries by
    the package as it is today, from the policy's files as they are today (committed: an ignored run directory
    is never taken)."""
    if found is None:
        return False
    record, row = found
    source = pathlib.Path(policy.split(":")[0])  # a run directory's checkpoint selector after ':'
    files = [PACKAGE_DIR, *([source] if source.exists() else [])]  # a name (heuristic, pretrained:X): the package
    return (all(c in record for c in columns) and all(row.get(k) == v for k, v in here.items())
            and unchanged_since(row["commit"], files))  # fmt: skip


def tables(results: dict[str, list[dict]], columns: list[str]) -> str:
    """One markdown table per figure: rows the labels, columns the worlds (and the family's worst decile)."""
    lines = []
    for label, key, scale in FIGURES:
        extra = [c for c in columns if key == "success_rate" and any("worst_decile_success" in r[c] for runs in
                                                                     results.values() for r in runs)]  # fmt: skip
        heads = columns + [f"{c} worst 10%" for c in extra]
        lines += [f"**{label}**", "", f"| policy | {' | '.join(heads)} |", "|---" * (len(heads) + 1) + "|"]
        for name, runs in results.items():
            cells = [cell([r[c].get(key) for r in runs], scale) for c in columns]
            cells += [cell([r[c].get("worst_decile_success") for r in runs], scale) for c in extra]
            lines.append(f"| {name} ({len(runs)}) | {' | '.join(cells)} |")
        lines.append("")
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True)
class Args(LabelledPolicies):
    """Policies across worlds and team sizes."""

    worlds: tuple[str, ...] = ("S0", "S1", "S2", "S3", "S4", "S5")
    """scenarios or map files"""
    family: tuple[str, ...] = ()
    """family splits to add (family:test: the held-out worlds, with their worst-decile success)"""
    teams: tuple[int, ...] = (2, 3, 4, 5, 6)
    """team sizes flown on S0"""
    evader: str | None = None
    """the evader of the worlds (None: each scenario's own, evasive for S0-S5)"""
    reuse: str | None = None
    """an earlier table's directory: its policies flown with these episodes, seed, evader and columns on this
    machine and library versions, by today's package from today's policy files, are taken from it, each with its
    own commit, instead of flown again"""
    episodes: int = 1000
    """episodes per world and policy"""
    seed: int = 0
    """seed of the episodes (the same for every policy)"""


def main(argv: list[str] | None = None) -> None:
    a = tyro.cli(Args, args=argv)
    t0, commit = time.perf_counter(), git_commit()  # the code that runs is the code at the start
    named = parse(a.policies)
    columns = [*a.worlds, *a.family, *(f"S0 n={n}" for n in a.teams)]
    earlier = earlier_rows(a.reuse, a.episodes, a.seed, a.evader) if a.reuse else {}
    here = stamp()
    results: dict[str, list[dict]] = {}
    rows = []
    for label, policy in named:
        t = time.perf_counter()
        if reusable(policy, earlier.get(policy), columns, here):
            record, row = earlier[policy]
            row = {**row, "policy": f"{label}={policy}", "reused_from": a.reuse}
            record = {c: record[c] for c in columns}
        else:
            record = evaluate_policy_everywhere(policy, a.worlds, a.family, a.teams, a.evader, a.episodes, a.seed)
            row = {"policy": f"{label}={policy}", "commit": commit, **here, "seconds": round(time.perf_counter() - t, 1)}
        results.setdefault(label, []).append(record)
        rows.append(row)
    reused = sorted({r["commit"] for r in rows if "reused_from" in r})
    meta = {"commit": commit, "wall_clock_s": round(time.perf_counter() - t0, 1), "episodes": a.episodes,
            "seed": a.seed, "evader": a.evader, "policies": [f"{label}={policy}" for label, policy in named],
            "rows": rows}  # fmt: skip
    note = (f"{a.episodes} episodes per world and policy, seed {a.seed}, zero-shot; mean ± sd over the policies of "
            f"a label (their count in brackets).")
    if reused:
        note += (f" {sum('reused_from' in r for r in rows)} of the {len(rows)} policies were taken from "
                 f"`{a.reuse}`, flown at {', '.join(reused)} on this machine and library versions.")
    write(a.out, "uavsearch.experiments.generalist", argv, {"results": results}, meta, tables(results, columns), note)


if __name__ == "__main__":
    main()
