"""The heuristic planner is the bar for learned policies: it must clearly beat random actions."""

import jax

from uavsearch.algorithms.heuristic.policy import make_heuristic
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
