"""Longer checks (`make test-slow`): paper-sized evaluations and a million evader steps."""

import jax
import numpy as np
import pytest

from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.policy import random_policy
from uavsearch.env import SCENARIOS, make
from uavsearch.evaluation.metrics import aggregate
from uavsearch.evaluation.rollout import evaluate
from tests.env.test_evader import _random_run
from tests.helpers import assert_learns_clearly_above_random

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("evader", ["random", "evasive"])
def test_heuristic_far_above_random_over_1000_episodes(evader):
    p = make("S0", evader)
    h = aggregate(evaluate(jax.random.PRNGKey(0), make_heuristic(p), p, 1000), p)
    r = aggregate(evaluate(jax.random.PRNGKey(0), random_policy(p), p, 1000), p)
    assert h["success_ci95"][0] > 0.8 and r["success_ci95"][1] < 0.2
    assert h["collision_departure_ci95"][1] < 0.05


@pytest.mark.parametrize("scenario", list(SCENARIOS))
def test_heuristic_on_every_scenario_over_1000_episodes(scenario):
    p = make(scenario, "evasive")
    m = aggregate(evaluate(jax.random.PRNGKey(2), make_heuristic(p), p, 1000), p)
    assert m["success_ci95"][0] > 0.5, m


def test_evader_invariants_over_a_million_steps_in_the_dense_scenario():
    p = make("S2", "evasive")
    for seed in range(10):  # 10 x 102,400 steps
        before, after, obstacles, seen, respawn, new_obstacles = (np.asarray(x) for x in _random_run(p, jax.random.PRNGKey(seed)))
        pts = np.concatenate([after.reshape(-1, 2), respawn.reshape(-1, 2)])
        rects = np.concatenate([obstacles.reshape(-1, p.n_obstacles, 4), new_obstacles.reshape(-1, p.n_obstacles, 4)])
        inside = (pts[:, None, 0] >= rects[..., 0]) & (pts[:, None, 0] <= rects[..., 2]) & (
            pts[:, None, 1] >= rects[..., 1]) & (pts[:, None, 1] <= rects[..., 3])  # fmt: skip
        assert not inside.any() and (pts >= 0).all() and (pts <= p.size).all()
        np.testing.assert_allclose(np.linalg.norm(after - before, axis=-1), 12.0, atol=1e-3)


def test_ngasac_learns_clearly_above_random_on_a_reduced_budget():
    """10,000 steps of NGASAC on S0 against the evasive evader, then 500 evaluation episodes each."""
    from uavsearch.algorithms.sac.config import SACConfig
    from uavsearch.algorithms.sac.train import make_trainer

    assert_learns_clearly_above_random(make_trainer(SACConfig(steps=10_000, buffer_size=10_000)))


def test_maddpg_learns_clearly_above_random_on_a_reduced_budget():
    """100,000 steps of MADDPG on S0 against the evasive evader, then 500 evaluation episodes each."""
    from uavsearch.algorithms.maddpg.config import MADDPGConfig
    from uavsearch.algorithms.maddpg.train import make_trainer

    assert_learns_clearly_above_random(make_trainer(MADDPGConfig(steps=100_000, buffer_size=100_000)))


def test_update_latency_benchmark_keys():
    from uavsearch.bench.update_latency import run

    res = run(repeats=1, updates=2, steps=2, mappo_iterations=1)
    for k in ("ngasac_update_ms", "masac_update_ms", "maddpg_update_ms", "ngasac_train_step_ms",
              "est_minutes_5e5_steps", "mappo_env_steps_per_s"):
        assert res[k] > 0, k
    assert abs(res["est_minutes_5e5_steps"] - res["ngasac_train_step_ms"] * 5e5 / 6e4) < 0.1
