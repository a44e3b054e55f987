"""Evaluate or render a policy by name: what `uavsearch evaluate`, `uavsearch render`, the demo and the reports share.

It sits above the registry (policies and trained runs by name) and the evaluator; the CLI only
parses arguments and prints.
"""

from __future__ import annotations

import json
import pathlib
import time

import jax


SELECTION_STREAM = 0x5E1EC7  # folded into the seed's key: selection episodes are not the reporting ones


def setup(policy: str, scenario: str, evader: str | None, **overrides):
    """(env params, Policy) of a policy name or run directory in a scenario (ValueError names a bad input)."""
    from uavsearch.algorithms.registry import resolve
    from uavsearch.env.make import make

    return resolve(policy, make(scenario, evader, **overrides))


def evaluate_policy(policy: str, scenario: str = "S0", evader: str | None = None, episodes: int = 1000, seed: int = 0,
                    out: str | pathlib.Path | None = None, **overrides) -> tuple[dict, dict]:  # fmt: skip
    """(metrics, meta) of `episodes` episodes (one vmapped rollout); with `out`, both are written there as JSON.

    `overrides` change the scenario's EnvParams, e.g. reward="paper" to count the same episodes' returns in the paper's reading.
    """
    from uavsearch.algorithms.registry import resolve_builder
    from uavsearch.env.make import make
    from uavsearch.evaluation.metrics import aggregate
    from uavsearch.evaluation.rollout import evaluate_in

    _check_episodes(episodes)
    from uavsearch.env.worlds import parse

    if parse(scenario) is not None:  # a family's split: one world per episode
        if overrides:
            raise ValueError(f"scenario={scenario!r}: a family's worlds take no overrides (got {sorted(overrides)})")
        results, meta = evaluate_worlds(policy, [scenario], evader, episodes, seed)
        _write(out, {**results[scenario], "meta": meta})
        return results[scenario], meta
    params, build, weights = resolve_builder(policy, make(scenario, evader, **overrides))
    t0 = time.perf_counter()
    metrics = aggregate(evaluate_in(jax.random.PRNGKey(seed), build, weights, params, episodes), params)
    meta = {"policy": policy, "scenario": scenario, "evader": params.evader, "seed": seed,
            "wall_clock_s": round(time.perf_counter() - t0, 3)}  # fmt: skip
    _write(out, {**metrics, "meta": meta})
    return metrics, meta


def _check_episodes(episodes: int) -> None:
    """A ValueError unless `episodes` is positive."""
    if episodes <= 0:
        raise ValueError(f"episodes={episodes} must be > 0")


def _write(out, data: dict) -> None:
    """Write `data` as JSON to `out` (its folder made), if `out` is given."""
    if out:
        path = pathlib.Path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=2) + "\n")


def worlds_of(policy: str, scenarios, evader: str | None):
    """[(scenario, env params, build, weights)] of a policy in each scenario, as `resolve_builder` gives them
    (a family's: its base parameters, which every world of it shares)."""
    from uavsearch.algorithms.registry import resolve_builder
    from uavsearch.env import worlds
    from uavsearch.env.make import make

    if not scenarios:
        raise ValueError("scenarios=() must name at least one scenario")
    out = []
    for name in scenarios:
        family = worlds.parse(name)
        if family is not None and evader is not None:
            raise ValueError(f"evader={evader!r}: a family draws the evader of each world; leave --evader out for {name!r}")
        out.append((name, *resolve_builder(policy, family[0].base() if family else make(name, evader))))
    return out


def family_records(name: str, params, build, weights, episodes: int, seed: int):
    """The records of `episodes` episodes in a family's split, one world each (see env/worlds.py)."""
    from uavsearch.env import worlds
    from uavsearch.evaluation.rollout import evaluate_family

    family, split = worlds.parse(name)
    return evaluate_family(jax.random.PRNGKey(seed), build, weights, family, split, params, episodes)


def evaluate_worlds(policy: str, scenarios, evader: str | None = None, episodes: int = 1000, seed: int = 0,
                    out: str | pathlib.Path | None = None) -> tuple[dict, dict]:  # fmt: skip
    """({scenario: metrics}, meta) of one policy in several worlds, `episodes` episodes each from `seed`.

    Worlds that differ only in values (obstacles, starts, team size, evader, bounds, reward reading) share
    a spec (`world.group_by_spec`: the most searcher and obstacle slots among them), so the rollout
    compiles once per spec, not once per world. A world evaluated beside others may have more slots than
    alone; the slots it does not use change nothing but the order of some floating-point sums, so its
    metrics match its own `evaluate_policy` up to that rounding (tested), not always bit for bit.
    A family's split (`family:test`) runs each episode in its own world, in one program of its own.
    """
    from uavsearch.env import worlds as family_worlds
    from uavsearch.env.world import bind, group_by_spec
    from uavsearch.evaluation.metrics import aggregate
    from uavsearch.evaluation.rollout import evaluate_in

    _check_episodes(episodes)
    every = worlds_of(policy, scenarios, evader)
    single = [w for w in every if family_worlds.parse(w[0]) is None]
    groups = group_by_spec([w[1] for w in single])
    t0 = time.perf_counter()
    results = {}
    for spec, members in groups:
        for name, params, build, weights in (single[i] for i in members):
            rec = evaluate_in(jax.random.PRNGKey(seed), build, weights, bind(params, spec), episodes)
            results[name] = {**aggregate(rec, params), "evader": params.evader}
    families = [w for w in every if family_worlds.parse(w[0]) is not None]
    for name, params, build, weights in families:
        rec = family_records(name, params, build, weights, episodes, seed)
        results[name] = {**aggregate(rec, params), "evader": "either"}
    results = {name: results[name] for name in scenarios}
    meta = {"policy": policy, "scenarios": list(scenarios), "seed": seed, "episodes": episodes,
            "programs": len(groups) + len(families), "wall_clock_s": round(time.perf_counter() - t0, 3)}  # fmt: skip
    _write(out, {"worlds": results, "meta": meta})
    return results, meta


def evaluate_both_readings(policy: str, scenario: str, evader: str | None, episodes: int, seed: int) -> tuple[dict, dict]:
    """evaluate_policy's (metrics, meta), the same episodes' returns in the paper's reading added to the
    metrics as paper_reward_mean and paper_reward_std (None in a family's split, whose worlds take no
    override; its evader is "either")."""
    metrics, meta = evaluate_policy(policy, scenario, evader, episodes, seed)
    from uavsearch.env.worlds import parse

    if parse(scenario) is not None:  # a family's worlds take no overrides: no second reading
        return {**metrics, "paper_reward_mean": None, "paper_reward_std": None}, {**meta, "evader": "either"}
    paper, _ = evaluate_policy(policy, scenario, evader, episodes, seed, reward="paper")
    return {**metrics, "paper_reward_mean": paper["reward_mean"], "paper_reward_std": paper["reward_std"]}, meta


def select_checkpoint(run: str | pathlib.Path, scenario: str, evader: str | None, episodes: int = 300,
                      seed: int = 0) -> dict:  # fmt: skip
    """Re-evaluate a run's top candidates (checkpoints/top, else its best) on `episodes` fresh episodes.

    The training evaluations that ranked them were 50 episodes each, so the top of them overstates
    its checkpoint; these episodes come from a key stream apart from the reporting one (seed's own),
    the same episodes for every candidate. Returns {"chosen": "run:step_N" (or "run:best"), "step",
    "episodes", "candidates": {step: {"training_eval", "selection"}}}.
    """
    from uavsearch.algorithms.common import checkpoint
    from uavsearch.algorithms.registry import resolve_weights
    from uavsearch.env import worlds
    from uavsearch.env.make import make
    from uavsearch.evaluation.metrics import aggregate
    from uavsearch.evaluation.rollout import evaluate_weights

    from uavsearch.algorithms.common.rundir import RunDir

    run = pathlib.Path(run)
    dirs = RunDir(run).tops() or [RunDir(run).best]
    family = worlds.parse(scenario)  # a family's split: each episode in one of its worlds
    # the scenario as this policy observes and acts in it; the best checkpoint's weights as the template
    params, builder, template = resolve_weights(f"{run}:best", family[0].base() if family else make(scenario, evader))
    key = jax.random.fold_in(jax.random.PRNGKey(seed), SELECTION_STREAM)
    candidates = {}
    for d in dirs:
        weights, _, trained = checkpoint.load(d, template)
        m = aggregate(evaluate_weights(key, builder, weights, params, episodes, family), params)
        candidates[trained["step"]] = {"training_eval": trained["success_rate"], "selection": m["success_rate"],
                                       "spec": f"{run}:{d.name}"}  # fmt: skip
    step = max(candidates, key=lambda s: (candidates[s]["selection"], -s))
    return {"chosen": candidates[step]["spec"], "step": step, "episodes": episodes,
            "candidates": {s: {k: c[k] for k in ("training_eval", "selection")} for s, c in sorted(candidates.items())}}


def _recorder(policy: str, scenario: str, evader: str | None):
    """(env params, seed -> (record, initial state, trajectory) of one episode) of a policy in a scenario; in a
    family's split, episode seed s flies the world that split gives its first episode under seed s."""
    from uavsearch.env import worlds
    from uavsearch.evaluation.rollout import family_worlds, record_episode, record_in

    family = worlds.parse(scenario)
    if family is None:
        params, pol = setup(policy, scenario, evader)
        return params, lambda s: record_episode(jax.random.PRNGKey(s), pol, params)
    (_, params, build, weights), = worlds_of(policy, [scenario], evader)
    fam, split = family

    def one(s):
        key = jax.random.PRNGKey(s)
        env = family_worlds(key, fam, split, params, 1)
        rec, (s0, traj) = record_in(key, build, weights, env, 1, batched=True)
        return jax.tree.map(lambda x: x[0], (rec, s0, traj))

    return params, one


def record_policy(policy: str, scenario: str = "S0", evader: str | None = None, seed: int = 0,
                  min_success_s: float | None = None, tries: int = 20) -> dict:  # fmt: skip
    """One episode of a policy: its states (the initial one and one per step), env params, outcome, its
    episode seed and a title.

    With `min_success_s`, the episode is the first of seeds seed, seed + 1, ... (at most `tries`) that
    succeeds after at least that many seconds, or seed's own if none does: a figure then shows a typical
    success rather than whatever the first seed gives (one compiled program runs every try).
    """
    from uavsearch.plotting.trajectories import episode_states

    if tries <= 0:
        raise ValueError(f"tries={tries} must be > 0")
    params, one = _recorder(policy, scenario, evader)
    first = None
    for s in range(seed, seed + (1 if min_success_s is None else tries)):
        episode = (s, *one(s))
        first = first or episode
        rec = episode[1]
        if min_success_s is None or (bool(rec.success) and int(rec.length) * params.dt >= min_success_s):
            break
    else:
        episode = first  # none qualified: seed's own
    s, rec, s0, traj = episode
    fell = bool(rec.collision | rec.departure)
    outcome = "success" if bool(rec.success) else ("collision/departure" if fell else "timeout")
    from uavsearch.env.worlds import parse

    evader_of = "a drawn world" if parse(scenario) else params.evader
    title = f"{policy} on {scenario} ({evader_of}), seed {s}: {outcome} at t = {int(rec.length) * params.dt:.0f} s"
    return {"states": episode_states(s0, traj, int(rec.length)), "params": params, "outcome": outcome,
            "return": float(rec.ret), "seed": s, "title": title}  # fmt: skip


def render_policy(policy: str, out: str | pathlib.Path, scenario: str = "S0", evader: str | None = None, seed: int = 0,
                  every: int = 1) -> dict:  # fmt: skip
    """Record one episode and write its GIF to `out` and its trajectory PNG beside it; returns its outcome."""
    from uavsearch.plotting.trajectories import episode_gif, trajectory_figure

    if every <= 0:
        raise ValueError(f"every={every} must be > 0")
    ep = record_policy(policy, scenario, evader, seed)
    gif = pathlib.Path(out)
    gif.parent.mkdir(parents=True, exist_ok=True)
    trajectory_figure(ep["states"], ep["params"], gif.with_suffix(".png"), ep["title"])
    episode_gif(ep["states"], ep["params"], gif, every=every)
    return {"gif": str(gif), "png": str(gif.with_suffix(".png")), "outcome": ep["outcome"], "return": ep["return"]}
