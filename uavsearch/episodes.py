"""Evaluate or render a policy by name: what `uavsearch evaluate`, `uavsearch render`, the demo and the reports share.

It sits above the registry (policies and trained runs by name) and the evaluator; the CLI only
parses arguments and prints.
"""

from __future__ import annotations

import json
import pathlib
import time

import jax


def setup(policy: str, scenario: str, evader: str | None):
    """(env params, Policy) of a policy name or run directory in a scenario (ValueError names a bad input)."""
    from uavsearch.algorithms.registry import resolve
    from uavsearch.env.make import make

    return resolve(policy, make(scenario, evader))


def evaluate_policy(policy: str, scenario: str = "S0", evader: str | None = None, episodes: int = 1000, seed: int = 0,
                    out: str | pathlib.Path | None = None) -> tuple[dict, dict]:  # fmt: skip
    """(metrics, meta) of `episodes` episodes (one vmapped rollout); with `out`, both are written there as JSON."""
    from uavsearch.evaluation.metrics import aggregate
    from uavsearch.evaluation.rollout import evaluate

    if episodes <= 0:
        raise ValueError(f"episodes={episodes} must be > 0")
    params, pol = setup(policy, scenario, evader)
    t0 = time.perf_counter()
    metrics = aggregate(evaluate(jax.random.PRNGKey(seed), pol, params, episodes), params)
    meta = {"policy": policy, "scenario": scenario, "evader": params.evader, "seed": seed,
            "wall_clock_s": round(time.perf_counter() - t0, 3)}  # fmt: skip
    if out:
        path = pathlib.Path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({**metrics, "meta": meta}, indent=2) + "\n")
    return metrics, meta


def render_policy(policy: str, out: str | pathlib.Path, scenario: str = "S0", evader: str | None = None, seed: int = 0,
                  every: int = 1) -> dict:  # fmt: skip
    """Record one episode and write its GIF to `out` and its trajectory PNG beside it; returns its outcome."""
    from uavsearch.evaluation.rollout import record_episode
    from uavsearch.plotting.trajectories import episode_gif, episode_states, trajectory_figure

    if every <= 0:
        raise ValueError(f"every={every} must be > 0")
    params, pol = setup(policy, scenario, evader)
    rec, s0, traj = record_episode(jax.random.PRNGKey(seed), pol, params)
    states = episode_states(s0, traj, int(rec.length))
    gif = pathlib.Path(out)
    gif.parent.mkdir(parents=True, exist_ok=True)
    outcome = "success" if bool(rec.success) else ("collision/departure" if bool(rec.collision | rec.departure) else "timeout")
    title = f"{policy} on {scenario} ({params.evader}), seed {seed}: {outcome} at t = {int(rec.length) * params.dt:.0f} s"
    trajectory_figure(states, params, gif.with_suffix(".png"), title)
    episode_gif(states, params, gif, every=every)
    return {"gif": str(gif), "png": str(gif.with_suffix(".png")), "outcome": outcome, "return": float(rec.ret)}
