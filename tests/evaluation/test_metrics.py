"""Metrics on hand-built episode records, and rollout records against a slow reference loop."""

import math

import jax
import numpy as np

from uavsearch.policy import random_policy
from uavsearch.env import make
from uavsearch.env.core import reset, step_env
from uavsearch.evaluation.metrics import aggregate, wilson
from uavsearch.evaluation.rollout import EpisodeRecord, evaluate

P = make("S0", "evasive")


def _records():
    # a success at 50 s, a collision at 30 s, a timeout; the success had two resolved losses (5 s in all);
    # the timeout lost the evader twice: 4 s until its re-detection, then 3 s still open at the end
    return EpisodeRecord(
        ret=np.array([1.0, 3.0, -2.0]),
        success=np.array([True, False, False]),
        collision=np.array([False, True, False]),
        departure=np.array([False, False, False]),
        length=np.array([50, 30, 140]),
        first_seen=np.array([20, -1, 100]),
        lost_steps=np.array([5, 0, 7]),
        losses=np.array([2, 0, 2]),
        open_loss_steps=np.array([0, 0, 3]),
        focused_steps=np.array([5, 0, 7]),
    )


def test_aggregate_by_hand():
    m = aggregate(_records(), P)
    assert m["episodes"] == 3
    assert math.isclose(m["reward_mean"], 2 / 3) and math.isclose(m["reward_std"], math.sqrt(19 / 3))
    assert math.isclose(m["success_rate"], 1 / 3) and math.isclose(m["collision_departure_rate"], 1 / 3)
    # failures count as T_max = 140 s: (50 + 140 + 140) / 3
    assert math.isclose(m["task_time_mean"], 110.0) and math.isclose(m["task_time_std"], math.sqrt(2700))
    # never seen counts as 140 s
    assert math.isclose(m["search_time_mean"], (20 + 140 + 100) / 3)
    # time lost before a re-detection (SPEC.md §3), over the episodes that had one: 5 s and 4 s
    assert m["episodes_with_loss"] == 2 and m["episodes_with_redetection"] == 2
    assert math.isclose(m["disappearance_time_mean"], 4.5) and math.isclose(m["disappearance_time_std"], math.sqrt(0.5))
    # the loss still open at the timeout is reported on its own: 3 s, one episode
    assert m["episodes_with_unresolved_loss"] == 1
    assert m["unresolved_loss_time_mean"] == 3.0 and m["unresolved_loss_time_std"] == 0.0
    # focused time over every episode, losses over the episodes that found the evader (two of them)
    assert math.isclose(m["focused_time_mean"], 4.0) and m["losses_per_found_episode"] == 2.0


def test_a_loss_never_resolved_is_no_disappearance_time():
    r = _records()._replace(losses=np.array([0, 0, 1]), lost_steps=np.array([0, 0, 6]), open_loss_steps=np.array([0, 0, 6]))
    m = aggregate(r, P)
    assert m["disappearance_time_mean"] is None and m["episodes_with_redetection"] == 0
    assert m["unresolved_loss_time_mean"] == 6.0 and m["episodes_with_loss"] == 1


def test_no_losses_gives_none_not_nan():
    r = _records()._replace(losses=np.zeros(3, int), lost_steps=np.zeros(3, int), open_loss_steps=np.zeros(3, int))
    m = aggregate(r, P)
    assert m["disappearance_time_mean"] is None and m["episodes_with_loss"] == 0
    assert m["unresolved_loss_time_mean"] is None


def test_wilson_interval_by_hand():
    lo, hi = wilson(0, 10)
    assert lo == 0.0 and math.isclose(hi, 1.959964**2 / (10 + 1.959964**2), rel_tol=1e-5)
    lo, hi = wilson(50, 100)
    half = 1.959964 * math.sqrt(0.25 / 100 + 1.959964**2 / 40000) / (1 + 1.959964**2 / 100)
    assert math.isclose(lo, 0.5 - half, rel_tol=1e-5) and math.isclose(hi, 0.5 + half, rel_tol=1e-5)


def test_rollout_matches_a_python_loop():
    policy = random_policy(P)
    key = jax.random.PRNGKey(11)
    rec = evaluate(key, policy, P, 3)
    step = jax.jit(step_env, static_argnums=3)
    for i, k in enumerate(jax.random.split(key, 3)):
        k_reset, k_init, k_loop = jax.random.split(k, 3)
        obs, s = reset(k_reset, P)
        ret, n, focused = 0.0, 0, 0
        for kk in jax.random.split(k_loop, P.max_steps):
            k_act, k_env = jax.random.split(kk)
            a, _ = policy.act(k_act, obs, ())
            obs, s, r, term, trunc, info = step(k_env, s, a, P)
            ret, n, focused = ret + float(r), n + 1, focused + int(int(s.phase) == 2)
            if bool(term | trunc):
                break
        assert int(rec.length[i]) == n
        assert math.isclose(float(rec.ret[i]), ret, rel_tol=1e-4, abs_tol=1e-4)
        assert bool(rec.success[i]) == bool(info["success"])
        assert bool(rec.collision[i]) == bool(info["collision"]) and bool(rec.departure[i]) == bool(info["departure"])
        assert int(rec.lost_steps[i]) == int(s.lost_total) and int(rec.open_loss_steps[i]) == int(s.lost_steps)
        assert int(rec.focused_steps[i]) == focused
