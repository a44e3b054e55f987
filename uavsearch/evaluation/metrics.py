"""Aggregate metrics of §5.3 from episode records: means, standard deviations, rate intervals.

Conventions (documented in docs/choices.md): task time is the success time, T_max for every
failure; search time is the first detection, T_max if never; disappearance time (SPEC.md §3) is
the time lost before a re-detection, added over an episode's resolved losses and averaged over
the episodes that had one; a loss still open at the episode's end is not in it but in the
unresolved-loss time, averaged over the episodes that ended with one. Standard deviations are
sample (ddof = 1); rate intervals are Wilson score 95% intervals.
"""

from __future__ import annotations

import math

import numpy as np

from uavsearch.evaluation.rollout import EpisodeRecord

Z95 = 1.959963984540054


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z**2 / n
    centre = (p + z**2 / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _mean_std(x: np.ndarray) -> tuple[float | None, float | None]:
    """Mean and sample std, None for an empty sample (std 0 for a single value)."""
    if x.size == 0:
        return None, None
    return float(np.mean(x)), float(np.std(x, ddof=1)) if x.size > 1 else 0.0


def per_episode(rec: EpisodeRecord, params) -> dict[str, np.ndarray]:
    """Per-episode metric arrays in seconds and flags."""
    r = {k: np.asarray(v) for k, v in rec._asdict().items()}
    t_max = params.max_steps * params.dt
    success = r["success"].astype(bool)
    failed = (r["collision"] | r["departure"]).astype(bool)
    ended_lost = r["open_loss_steps"] > 0
    return {
        "reward": r["ret"].astype(np.float64),
        "success": success,
        "collision_departure": failed,
        "task_time": np.where(success, r["length"] * params.dt, t_max),
        "search_time": np.where(r["first_seen"] >= 0, r["first_seen"] * params.dt, t_max),
        "disappearance_time": (r["lost_steps"] - r["open_loss_steps"]) * params.dt,
        "unresolved_loss_time": r["open_loss_steps"] * params.dt,
        "had_loss": r["losses"] > 0,
        "had_redetection": r["losses"] - ended_lost > 0,
        "ended_lost": ended_lost,
        "found": r["first_seen"] >= 0,
        "losses": r["losses"].astype(np.float64),
        "focused_time": r["focused_steps"] * params.dt,
    }


def aggregate(rec: EpisodeRecord, params) -> dict:
    """The metrics table of one evaluation as a JSON-ready dict."""
    m = per_episode(rec, params)
    n = int(m["reward"].size)
    out: dict = {"episodes": n}
    out["reward_mean"], out["reward_std"] = _mean_std(m["reward"])
    k = int(m["success"].sum())
    out["success_rate"], out["success_ci95"] = k / n, list(wilson(k, n))
    out["task_time_mean"], out["task_time_std"] = _mean_std(m["task_time"])
    f = int(m["collision_departure"].sum())
    out["collision_departure_rate"], out["collision_departure_ci95"] = f / n, list(wilson(f, n))
    out["search_time_mean"], out["search_time_std"] = _mean_std(m["search_time"])
    lost = m["disappearance_time"][m["had_redetection"]]
    out["disappearance_time_mean"], out["disappearance_time_std"] = _mean_std(lost)
    unresolved = m["unresolved_loss_time"][m["ended_lost"]]
    out["unresolved_loss_time_mean"], out["unresolved_loss_time_std"] = _mean_std(unresolved)
    out["episodes_with_loss"] = int(m["had_loss"].sum())
    out["episodes_with_redetection"] = int(m["had_redetection"].sum())
    out["episodes_with_unresolved_loss"] = int(m["ended_lost"].sum())
    out["focused_time_mean"], _ = _mean_std(m["focused_time"])
    out["losses_per_found_episode"], _ = _mean_std(m["losses"][m["found"]])
    return out
