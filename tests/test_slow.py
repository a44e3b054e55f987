"""Longer checks (`make test-slow`): paper-sized evaluations and a million evader steps."""

import jax
import numpy as np
import pytest

from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.algorithms.policy import random_policy
from uavsearch.env import SCENARIOS, make
from uavsearch.evaluation.metrics import aggregate
from uavsearch.evaluation.rollout import evaluate
from tests.env.test_evader import _random_run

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
    from uavsearch.algorithms.sac.train import make_train, make_trainer
    from uavsearch.evaluation.rollout import evaluate_weights

    cfg = SACConfig(steps=10_000, buffer_size=10_000)
    trainer = make_trainer(cfg)
    state, _ = jax.jit(make_train(cfg))(jax.random.PRNGKey(0))
    p = trainer.env_params
    learned = aggregate(evaluate_weights(jax.random.PRNGKey(7), trainer.policy, trainer.weights(state), p, 500), p)
    rand = aggregate(evaluate(jax.random.PRNGKey(7), random_policy(p), p, 500), p)
    # clearly above: the 95% intervals do not overlap, and the rate is at least five times random's
    assert learned["success_ci95"][0] > rand["success_ci95"][1], (learned, rand)
    assert learned["success_rate"] > 5 * rand["success_rate"] + 0.02
    assert learned["collision_departure_rate"] < rand["collision_departure_rate"] - 0.5


def test_update_latency_benchmark_keys():
    from uavsearch.bench.update_latency import run

    res = run(repeats=1, updates=2, steps=2)
    for k in ("ngasac_update_ms", "masac_update_ms", "ngasac_train_step_ms", "est_minutes_5e5_steps"):
        assert res[k] > 0, k
    assert abs(res["est_minutes_5e5_steps"] - res["ngasac_train_step_ms"] * 5e5 / 6e4) < 0.1
