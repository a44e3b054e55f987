"""Where a policy fails: how each of its episodes on one world ends (`family_breakdown`'s five outcomes: success,
collision or departure, never found, lost at the end, other timeout), and every collision and departure with the
searcher, the kind, the step, the phase and the point, grouped by where they happen.

    python -m uavsearch.experiments.failures --policy results/x/report_s0 --scenario S0 --episodes 1000 \
        --out results/x_failures

The episodes are those `evaluate` and the generalist table fly under the same seed (the same keys), so the
shares here split their collision/departure column. A deterministic policy on a world with fixed starts flies
one path until something random (the evader) makes it differ, so a single mistake on that path repeats in
every episode still on it: the groups show whether a failure rate is many slips or one replayed path.
Writes metrics.json (the outcome counts, every failing episode, the groups, the command, commit, machine and
wall-clock),
table.md, and path.png (the first episode of the largest group).
"""

from __future__ import annotations

import dataclasses
import time

import jax
import numpy as np
import tyro

from uavsearch.experiments.labelled import write
from uavsearch.provenance import git_commit

PLACES = 1  # decimals of a failure point in metres: failures at the same rounded point and step are one group


def failure_kinds(pos: np.ndarray, obstacles: np.ndarray, active: np.ndarray, size: float,
                  safe_distance: float) -> list[list[str]]:  # fmt: skip
    """Per searcher, what it fails by at positions pos [N, 2] (the env's rules, `env.core._failures`):
    'obstacle k' for each obstacle k [M, 4] (x0, y0, x1, y1, closed) it is inside, 'searcher j' for each active
    teammate nearer than safe_distance, 'boundary' outside [0, size]^2; [] for an inactive searcher."""
    from uavsearch.env.geometry import inside_area, inside_rects  # comparisons alone: numpy in, numpy out

    inside, within = inside_rects(pos, obstacles), inside_area(pos, size)
    near = np.linalg.norm(pos[:, None] - pos[None], axis=-1) < safe_distance
    out = []
    for i in range(len(pos)):
        if not active[i]:
            out.append([])
            continue
        kinds = [f"obstacle {k}" for k in np.flatnonzero(inside[i])]
        kinds += [f"searcher {j}" for j in np.flatnonzero(near[i] & active) if j != i]
        if not within[i]:
            kinds.append("boundary")
        out.append(kinds)
    return out


def group(failures: list[dict]) -> list[dict]:
    """Failures at the same step and rounded points of the same failing searchers, largest group first (ties by
    step): each {'episodes': [...], 'count', 'step', 'phase', 'searchers': {index: [kinds]}, 'points'}."""
    groups: dict[tuple, dict] = {}
    for f in failures:
        where = tuple((i, tuple(f["points"][i])) for i in sorted(f["searchers"], key=int))
        g = groups.setdefault((f["step"], where), {**{k: f[k] for k in ("step", "phase", "searchers", "points")},
                                                   "episodes": []})  # fmt: skip
        g["episodes"].append(f["episode"])
    out = sorted(groups.values(), key=lambda g: (-len(g["episodes"]), g["step"]))
    return [{**g, "count": len(g["episodes"])} for g in out]


def episode_failures(rec, traj, obstacles: np.ndarray, active: np.ndarray, size: float, safe_distance: float,
                     dt: float) -> list[dict]:  # fmt: skip
    """One dict per failing episode of a recorded batch (`rollout.record_in`) whose episodes have the obstacles
    [E, M, 4] and active searchers [E, N]: its last state's failing searchers with their kinds and rounded points,
    the step (1-based), time and phase."""
    from uavsearch.env.state import PHASE_NAMES

    fell = np.asarray(rec.collision | rec.departure)
    length = np.asarray(rec.length)
    positions, phases = np.asarray(traj.state.pos), np.asarray(traj.state.phase)  # one transfer each
    out = []
    for e in np.flatnonzero(fell):
        t = int(length[e]) - 1  # the step on which the episode ended
        pos = positions[e, t]
        kinds = failure_kinds(pos, obstacles[e], active[e], size, safe_distance)
        failing = {str(i): k for i, k in enumerate(kinds) if k}
        out.append({"episode": int(e), "step": t + 1, "time_s": (t + 1) * dt,
                    "phase": PHASE_NAMES[int(phases[e, t])], "searchers": failing,
                    "points": {i: np.round(pos[int(i)].astype(np.float64), PLACES).tolist() for i in failing}})  # fmt: skip
    return out


def record(policy: str, scenario: str, evader: str | None, episodes: int, seed: int):
    """(env params, records, initial states, trajectories, active searchers [E, N]) of a policy's episodes, the
    same keys as `evaluate`'s (a family's split: one world per episode, as `evaluate_family`)."""
    from uavsearch.env import worlds
    from uavsearch.episodes import worlds_of
    from uavsearch.env.world import as_env
    from uavsearch.evaluation.rollout import family_worlds, record_in

    (_, params, build, weights), = worlds_of(policy, [scenario], evader)
    key = jax.random.PRNGKey(seed)
    family = worlds.parse(scenario)
    if family is None:
        rec, (s0, traj) = record_in(key, build, weights, params, episodes)
        return params, rec, s0, traj, np.broadcast_to(np.asarray(as_env(params).active), (episodes, params.n_agents))
    envs = family_worlds(key, *family, params, episodes)  # each world has its own team
    rec, (s0, traj) = record_in(key, build, weights, envs, episodes, batched=True)
    return params, rec, s0, traj, np.asarray(envs.active)


def outcome_counts(rec, params) -> dict[str, int]:
    """{outcome: episodes} of a recorded batch, in `family_breakdown.OUTCOMES`' order."""
    from uavsearch.evaluation.metrics import per_episode
    from uavsearch.experiments.family_breakdown import OUTCOMES, outcomes

    counts = np.bincount(outcomes(per_episode(rec, params)), minlength=len(OUTCOMES))
    return dict(zip(OUTCOMES, counts.tolist()))


def table(failures: list[dict], groups: list[dict], episodes: int, top: int, ends: dict[str, int] | None = None) -> str:
    """The outcomes' shares (where given), the summary line and the largest `top` groups as markdown."""
    from uavsearch.experiments.family_breakdown import HEADS

    n = len(failures)
    points = f"{len(groups)} distinct point" + ("" if len(groups) == 1 else "s")
    shares = [f"{h.removesuffix(' %')} {100.0 * c / episodes:.1f}%" for h, c in zip(HEADS, (ends or {}).values())]
    lines = [f"Outcomes: {', '.join(shares)}.", ""] if shares else []
    lines += [f"{n} of {episodes} episodes ({100.0 * n / episodes:.1f}%) end in a collision or departure, at {points}.", "",
             "| group | episodes | % of all | step | phase | searcher: kind at point (m) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for k, g in enumerate(groups[:top]):
        what = "; ".join(f"{i}: {', '.join(kinds)} at ({g['points'][i][0]}, {g['points'][i][1]})"
                         for i, kinds in g["searchers"].items())  # fmt: skip
        lines.append(f"| {k} | {g['count']} | {100.0 * g['count'] / episodes:.1f} | {g['step']} | {g['phase']} | {what} |")
    return "\n".join(lines) + "\n"


@dataclasses.dataclass(frozen=True)
class Args:
    """Where a policy's episodes on one world end in a collision or departure."""

    policy: str
    """a run directory with its checkpoint, a report directory, pretrained:NAME, heuristic or random"""
    out: str
    """directory for metrics.json, table.md and path.png"""
    scenario: str = "S0"
    """scenario, map file or family split (family:test: one held-out world per episode)"""
    evader: str | None = None
    """the evader (None: the scenario's own; leave it out for a family)"""
    episodes: int = 1000
    """episodes (the same keys as `evaluate`'s under the same seed)"""
    seed: int = 0
    """seed of the episodes"""
    top: int = 10
    """groups listed in table.md (metrics.json keeps all)"""


def main(argv: list[str] | None = None) -> None:
    from uavsearch.plotting.trajectories import episode_states, trajectory_figure

    a = tyro.cli(Args, args=argv)
    if a.episodes <= 0 or a.top <= 0:
        raise SystemExit(f"episodes={a.episodes} and top={a.top} must both be positive")
    t0, commit = time.perf_counter(), git_commit()
    params, rec, s0, traj, active = record(a.policy, a.scenario, a.evader, a.episodes, a.seed)
    obstacles = np.asarray(s0.obstacles)  # [E, M, 4]: each episode's layout (a drawn one included)
    failures = episode_failures(rec, traj, obstacles, active, params.size, params.safe_distance, params.dt)
    groups = group(failures)
    ends = outcome_counts(rec, params)
    meta = {"commit": commit, "wall_clock_s": round(time.perf_counter() - t0, 1), "policy": a.policy,
            "scenario": a.scenario, "evader": a.evader, "episodes": a.episodes, "seed": a.seed}  # fmt: skip
    write(a.out, "uavsearch.experiments.failures", argv, {"outcomes": ends, "failures": failures, "groups": groups},
          meta, table(failures, groups, a.episodes, a.top, ends), f"Seed {a.seed}.")  # fmt: skip
    if groups:
        e = groups[0]["episodes"][0]
        one = jax.tree.map(lambda x: x[e], (s0, traj))
        trajectory_figure(episode_states(*one, groups[0]["step"]), params, f"{a.out}/path.png",
                          f"{a.policy} on {a.scenario}\nepisode {e}: the first of the largest failure group "
                          f"({groups[0]['count']} of {a.episodes} episodes)")  # fmt: skip


if __name__ == "__main__":
    main()
