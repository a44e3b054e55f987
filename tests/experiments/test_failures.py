"""Where a policy fails (`experiments/failures.py`): the kinds by hand, the grouping, and a small run whose
failures agree with the environment's own flags and with `evaluate`'s rate on the same keys."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uavsearch.episodes import evaluate_policy
from uavsearch.experiments import failures


def test_failure_kinds_by_hand():
    obstacles = np.array([[0.0, 0.0, 10.0, 10.0], [50.0, 50.0, 60.0, 70.0]])
    pos = np.array([[55.0, 70.0],  # on obstacle 1's closed top edge
                    [80.0, 80.0], [80.5, 80.0],  # 0.5 m apart, under the 1 m safe distance
                    [-0.1, 30.0],  # just outside the area
                    [5.0, 5.0]])  # inside obstacle 0 but not flying  # fmt: skip
    active = np.array([True, True, True, True, False])
    kinds = failures.failure_kinds(pos, obstacles, active, size=100.0, safe_distance=1.0)
    assert kinds == [["obstacle 1"], ["searcher 2"], ["searcher 1"], ["boundary"], []]
    far = failures.failure_kinds(pos[1:3] + 100.0, obstacles, active[1:3], size=100.0, safe_distance=0.4)
    assert far == [["boundary"], ["boundary"]]  # 0.5 m apart is clear of a 0.4 m safe distance


def _failure(episode, step, point, kinds=("obstacle 4",)):
    return {"episode": episode, "step": step, "time_s": float(step), "phase": "search",
            "searchers": {"0": list(kinds)}, "points": {"0": list(point)}}  # fmt: skip


def test_failures_at_one_step_and_point_are_one_group():
    rows = [_failure(0, 52, (419.2, 457.8)), _failure(1, 51, (415.0, 446.6)), _failure(2, 52, (419.2, 457.8)),
            _failure(5, 52, (419.2, 457.9)), _failure(7, 52, (419.2, 457.8))]  # fmt: skip
    groups = failures.group(rows)
    assert [g["count"] for g in groups] == [3, 1, 1]
    assert groups[0]["episodes"] == [0, 2, 7] and groups[0]["step"] == 52
    assert [g["step"] for g in groups[1:]] == [51, 52]  # ties: the earlier step first
    table = failures.table(rows, groups, episodes=10, top=2)
    assert table.startswith("5 of 10 episodes (50.0%)") and "at 3 distinct points" in table
    assert "| 0 | 3 | 30.0 | 52 | search | 0: obstacle 4 at (419.2, 457.8) |" in table
    assert sum(line.startswith("|") for line in table.splitlines()) == 4  # the header, its rule, the top two
    assert "at 1 distinct point." in failures.table(rows[:1], groups[1:2], episodes=10, top=1)


@pytest.mark.parametrize("scenario", ["S0", pytest.param("family:test", marks=pytest.mark.slow)])  # 35 s
def test_every_failure_is_found_and_named_as_the_environment_flags_it(scenario):
    params, rec, s0, traj, active = failures.record("random", scenario, None, 40, 3)
    found = failures.episode_failures(rec, traj, np.asarray(s0.obstacles), active, params.size, params.safe_distance,
                                      params.dt)  # fmt: skip
    collision, departure = np.asarray(rec.collision), np.asarray(rec.departure)
    assert [f["episode"] for f in found] == np.flatnonzero(collision | departure).tolist()
    assert len(found) >= 10  # the random policy fails often within 140 s
    for f in found:
        kinds = [k for ks in f["searchers"].values() for k in ks]
        e = f["episode"]
        assert any(k.startswith(("obstacle", "searcher")) for k in kinds) == collision[e]
        assert ("boundary" in kinds) == departure[e]
        assert f["step"] == int(rec.length[e])
    metrics, _ = evaluate_policy("random", scenario, None, 40, 3)  # the same keys: the same episodes
    assert len(found) / 40 == pytest.approx(metrics["collision_departure_rate"])
    ends = failures.outcome_counts(rec, params)
    assert sum(ends.values()) == 40 and ends["collision_departure"] == len(found)
    assert ends["success"] / 40 == pytest.approx(metrics["success_rate"])
    first_seen, lost = np.asarray(rec.first_seen), np.asarray(rec.open_loss_steps) > 0
    timeout = ~np.asarray(rec.success) & ~(collision | departure)
    assert ends["never_found"] == int((timeout & (first_seen < 0)).sum())
    assert ends["lost_at_end"] == int((timeout & (first_seen >= 0) & lost).sum())


def test_the_command_writes_its_table_and_the_largest_groups_path(tmp_path):
    failures.main(["--policy", "random", "--scenario", "S0", "--episodes", "40", "--seed", "3", "--top", "3",
                   "--out", str(tmp_path)])  # fmt: skip
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert sum(g["count"] for g in data["groups"]) == len(data["failures"]) > 0
    assert data["meta"]["commit"] and data["meta"]["seed"] == 3
    text = (tmp_path / "table.md").read_text()
    assert (tmp_path / "path.png").stat().st_size > 0 and "distinct points" in text
    share = 100.0 * data["outcomes"]["collision_departure"] / 40
    assert text.startswith("Outcomes: success ") and f"collision departure {share:.1f}%" in text
    with pytest.raises(SystemExit, match="episodes=0"):
        failures.main(["--policy", "random", "--episodes", "0", "--out", str(tmp_path)])
