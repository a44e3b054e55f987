"""The heuristic planner is the bar for learned policies: it must clearly beat random actions."""

import math
import types

import jax
import jax.numpy as jnp
import numpy as np

from uavsearch.algorithms.heuristic.policy import HeuristicConfig, _fan, make_heuristic
from uavsearch.policy import random_policy
from uavsearch.env import make
from uavsearch.evaluation.metrics import aggregate
from uavsearch.evaluation.rollout import evaluate


def test_heuristic_beats_random_on_s0_evasive():
    p = make("S0", "evasive")
    h = aggregate(evaluate(jax.random.PRNGKey(0), make_heuristic(p), p, 200), p)
    r = aggregate(evaluate(jax.random.PRNGKey(0), random_policy(p), p, 200), p)
    # intervals apart: the heuristic's lower bound above the random policy's upper bound
    assert h["success_ci95"][0] > r["success_ci95"][1]
    assert h["success_rate"] >= 0.6 and h["collision_departure_rate"] <= 0.15
    assert h["search_time_mean"] < r["search_time_mean"]


def test_heuristic_runs_on_every_scenario():
    for name in ("S1", "S2", "S3", "S4", "S5"):
        p = make(name, "evasive")
        m = aggregate(evaluate(jax.random.PRNGKey(1), make_heuristic(p), p, 50), p)
        assert m["success_rate"] > 0.2, (name, m)


def _numpy_fan(starts, size, cfg):
    """The fan-out plan of a team's starts [K, 2] in float64 numpy, written apart from the package's."""
    starts = np.asarray(starts, np.float64)
    c0 = starts.mean(axis=0)
    centre = np.full(2, size / 2)
    toward = math.atan2(*(centre - c0)[::-1]) if np.linalg.norm(centre - c0) > 1 else math.pi / 4
    k = len(starts)
    spread = math.radians(cfg.fan_degrees)
    offsets = np.zeros(1) if k == 1 else np.linspace(-spread / 2, spread / 2, k)
    left = (starts - c0) @ np.array([-math.sin(toward), math.cos(toward)])
    rank = np.argsort(np.argsort(left + 1e-9 * np.arange(k)))
    angles = toward + offsets[rank]
    rays = np.stack([np.cos(angles), np.sin(angles)], -1)
    with np.errstate(divide="ignore"):
        exits = np.min(np.where(rays > 1e-9, (size - cfg.ring_inset - c0) / rays, np.inf), axis=-1)
    return c0, rays, exits, np.where(offsets[rank] >= 0, 1.0, -1.0), offsets[rank]


def test_the_fan_plan_in_the_program_is_numpys_float64_plan_rounded():
    """Bitwise, for teams of 1-6 among six slots (random and clustered starts, some slots inactive), with the
    starts traced as a family's are; an inactive slot's plan is zeros."""
    cfg, size, n = HeuristicConfig(), 2000.0, 6
    rng = np.random.default_rng(0)
    starts = rng.uniform(100, 1900, (400, n, 2)).astype(np.float32)
    starts[:200] = (rng.uniform(100, 1900, (200, 1, 2)) + rng.uniform(-60, 60, (200, n, 2))).astype(np.float32)
    active = rng.permuted(np.arange(n)[None, :] < rng.integers(1, n + 1, (400, 1)), axis=1)
    plan = jax.jit(jax.vmap(lambda s, a: _fan(types.SimpleNamespace(n_agents=n, size=size, starts=s, active=a), cfg)))
    got = [np.asarray(x) for x in plan(jnp.asarray(starts), jnp.asarray(active))]
    assert got[1].dtype == np.float32
    for m in range(len(starts)):
        c0, *per = _numpy_fan(starts[m][active[m]], size, cfg)
        assert np.array_equal(got[0][m], np.float32(c0)), m
        for mine, ref in zip(got[1:], per):
            assert np.array_equal(mine[m][active[m]], np.asarray(ref, np.float32)), m
            assert not np.any(mine[m][~active[m]]), m
