"""Does a reading of the reward pay most for doing the task? Scripted farmers against the heuristic planner.

    python -m uavsearch.experiments.alignment --episodes 500 --out results/alignment

Three team policies share the heuristic planner's search, so they act alike until the evader is
first seen and differ only in what they do with it:
- `heuristic`: the planner itself, which tracks the evader to success;
- `stall`: the planner, but whenever the detection streak reaches T_s - STALL_MARGIN every searcher
  flies straight away from the evader, so the streak breaks before success and the team goes on
  earning the tracking and focused terms;
- `weave`: the planner, but while focused each searcher turns at its full rate whenever it is within
  WEAVE_RADIUS of beta, circling in and out of beta (the paper's +-C3/d pays more for each step in
  than it charges for the step out) instead of searching the suspected disc's rim.
For each reading the table gives the mean discounted return (at the learners' gamma) from the step
after the first detection, where the policies part, and from the start, with each policy's
success rate. A reading is aligned with the task when the heuristic's return exceeds both farmers'.
"""

from __future__ import annotations

import dataclasses
import json
import pathlib
import time
from functools import partial

import jax
import jax.numpy as jnp
import tyro

from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.env.geometry import wrap_angle
from uavsearch.env.make import make
from uavsearch.env.observation import ObsLayout
from uavsearch.env.params import parse_overrides
from uavsearch.env.state import FOCUSED, TRACK
from uavsearch.evaluation.rollout import _episode
from uavsearch.policy import Policy
from uavsearch.provenance import git_commit

STALL_MARGIN = 4  # the stall breaks contact once the streak reaches T_s - this
WEAVE_RADIUS = 30.0  # m from beta inside which the weave turns at its full rate


def _steer(want: jax.Array, heading: jax.Array, params) -> jax.Array:
    """Full-thrust actions [N, 2] turning as fast as allowed towards the wanted headings [N]."""
    turn = jnp.clip(wrap_angle(want - heading) / params.dt, -params.turn_rate_max, params.turn_rate_max)
    return jnp.stack([jnp.full_like(turn, params.accel_max), turn], -1)


def _read(layout: ObsLayout, obs: jax.Array, params):
    """(phase [], heading [N], world offset to the evader or beta [N, 2]) from observations [N, O]."""
    phase = jnp.argmax(layout.read(obs, "phase")[0])
    heading = jnp.arctan2(layout.read(obs, "heading_sin")[:, 0], layout.read(obs, "heading_cos")[:, 0])
    return phase, heading, layout.read(obs, "target_offset") * params.size


def stall(params) -> Policy:
    """The heuristic, except that it flees the evader whenever the streak nears T_s (carry: (planner's, streak))."""
    base, layout = make_heuristic(params), ObsLayout.of(params)

    def act(key, obs, carry):
        inner, streak = carry
        actions, inner = base.act(key, obs, inner)
        phase, heading, gap = _read(layout, obs, params)
        streak = jnp.where(phase == TRACK, streak + 1, 0)
        away = _steer(jnp.arctan2(-gap[:, 1], -gap[:, 0]), heading, params)
        flee = (phase == TRACK) & (streak >= params.monitor_steps - STALL_MARGIN)
        return jnp.where(flee, away, actions), (inner, streak)

    return Policy(init=lambda key: (base.init(key), jnp.int32(0)), act=act)


def weave(params) -> Policy:
    """The heuristic, except that while focused each searcher near beta circles at its full turn rate."""
    base, layout = make_heuristic(params), ObsLayout.of(params)

    def act(key, obs, carry):
        actions, carry = base.act(key, obs, carry)
        phase, heading, gap = _read(layout, obs, params)
        to_beta = _steer(jnp.arctan2(gap[:, 1], gap[:, 0]), heading, params)
        circle = jnp.stack([jnp.full_like(heading, params.accel_max), jnp.full_like(heading, params.turn_rate_max)], -1)
        near = (jnp.linalg.norm(gap, axis=-1) < WEAVE_RADIUS)[:, None]
        return jnp.where(phase == FOCUSED, jnp.where(near, circle, to_beta), actions), carry

    return Policy(init=base.init, act=act)


POLICIES = {"heuristic": make_heuristic, "stall": stall, "weave": weave}


@partial(jax.jit, static_argnums=(1, 2, 3, 4))
def discounted_returns(key: jax.Array, policy: Policy, params, n: int, gamma: float) -> dict:
    """Per episode ([n] each): discounted return from the start and from the step after the first detection
    (0 when never seen), success, and the steps spent focused."""

    def one(k):
        rec, (_, traj) = _episode(k, policy, params, True)
        t = jnp.arange(params.max_steps)
        start = jnp.where(rec.first_seen >= 0, rec.first_seen, params.max_steps)  # rewards from index first_seen on
        after = jnp.sum(jnp.where(t >= start, gamma ** (t - start) * traj.reward, 0.0))
        focused = jnp.sum((traj.state.phase == FOCUSED) & (t < rec.length))
        return {"from_start": jnp.sum(gamma**t * traj.reward), "after_detection": after, "success": rec.success,
                "focused_steps": focused}  # fmt: skip

    return jax.vmap(one)(jax.random.split(key, n))


def check(params, episodes: int, gamma: float, seed: int = 0) -> dict[str, dict]:
    """{policy: mean figures} under one parameter set (one reading), every policy on the same keys."""
    out = {}
    for name, build in POLICIES.items():
        r = discounted_returns(jax.random.PRNGKey(seed), build(params), params, episodes, gamma)
        out[name] = {k: float(jnp.mean(v.astype(jnp.float32))) for k, v in r.items()}
    return out


def aligned(figures: dict[str, dict]) -> bool:
    """The heuristic's return after the first detection exceeds every farmer's."""
    best = figures["heuristic"]["after_detection"]
    return all(best > f["after_detection"] for name, f in figures.items() if name != "heuristic")


def table(results: dict[str, dict[str, dict]]) -> str:
    """Markdown: one row per (reading, policy)."""
    lines = ["| reading | policy | discounted return after the first detection | from the start | success | "
             "focused steps | heuristic best? |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for reading, figures in results.items():
        verdict = "yes" if aligned(figures) else "no"
        for name, f in figures.items():
            lines.append(f"| {reading} | {name} | {f['after_detection']:.2f} | {f['from_start']:.2f} | "
                         f"{100 * f['success']:.1f}% | {f['focused_steps']:.1f} | {verdict} |")  # fmt: skip
    return "\n".join(lines) + "\n"


@dataclasses.dataclass(frozen=True)
class Args:
    """Score the heuristic and two farmers under each reading of the reward."""

    readings: tuple[str, ...] = ("aligned", "paper")
    """values of `reward` to compare"""
    scenario: str = "S0"
    evader: str | None = None
    """evader strategy: random or evasive (default: the scenario's own)"""
    episodes: int = 500
    gamma: float = 0.95
    seed: int = 0
    env_set: tuple[str, ...] = ()
    """KEY=VALUE EnvParams changes applied under every reading, e.g. shaping_explore=100"""
    out: str | None = None
    """write table.md and results.json here"""


def main(argv=None) -> dict:
    """Print the table (and write it with --out)."""
    a = tyro.cli(Args, args=argv, prog="python -m uavsearch.experiments.alignment")
    t0 = time.perf_counter()
    overrides = parse_overrides(a.env_set)
    results = {r: check(make(a.scenario, a.evader, **{**overrides, "reward": r}), a.episodes, a.gamma, a.seed)
               for r in a.readings}  # fmt: skip
    text = table(results)
    print(text)
    if a.out:
        out = pathlib.Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        cmd = (f"python -m uavsearch.experiments.alignment --readings {' '.join(a.readings)} --scenario {a.scenario}"
               + (f" --evader {a.evader}" if a.evader else "") + f" --episodes {a.episodes} --gamma {a.gamma} "
               f"--seed {a.seed}" + (f" --env-set {' '.join(a.env_set)}" if a.env_set else "") + f" --out {a.out}")  # fmt: skip
        meta = {"command": cmd, "commit": git_commit(), "wall_clock_s": round(time.perf_counter() - t0, 1)}
        (out / "table.md").write_text(text + f"\n{a.episodes} episodes per policy on {a.scenario}; `{cmd}` at "
                                      f"{meta['commit']}.\n")  # fmt: skip
        (out / "results.json").write_text(json.dumps({"results": results, "meta": meta}, indent=2) + "\n")
    return results


if __name__ == "__main__":
    main()
