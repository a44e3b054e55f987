"""Outcomes by world attribute in a family (`experiments/family_breakdown.py`): the five outcomes and the counts by
hand, and a small table of the heuristic checked against `evaluate`'s figures and the worlds drawn one by one."""

from __future__ import annotations

import json

import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.experiments import family_breakdown as fb


def test_each_episode_gets_exactly_one_outcome():
    # success; collision; timeout never found; timeout lost; timeout in view; a success that also saw a loss
    per_episode = {"success": np.array([1, 0, 0, 0, 0, 1], bool),
                   "collision_departure": np.array([0, 1, 0, 0, 0, 0], bool),
                   "found": np.array([1, 1, 0, 1, 1, 1], bool),
                   "ended_lost": np.array([0, 1, 0, 1, 0, 1], bool)}  # fmt: skip
    assert fb.outcomes(per_episode).tolist() == [0, 1, 2, 3, 4, 0]


def test_counts_by_group_by_hand():
    kinds = np.array([0, 0, 1, 3, 0, 2])
    groups = {"team": np.array(["2 searchers", "3 searchers", "2 searchers", "10 searchers", "3 searchers", "2 searchers"],
                               dtype=object)}  # fmt: skip
    c = fb.counts(kinds, groups)
    assert c["all"] == {"every world": [3, 1, 1, 1, 0]}
    assert list(c["team"]) == ["2 searchers", "3 searchers", "10 searchers"]  # by number, not by name
    assert c["team"]["2 searchers"] == [1, 1, 1, 0, 0] and c["team"]["3 searchers"] == [2, 0, 0, 0, 0]
    assert c["team"]["10 searchers"] == [0, 0, 0, 1, 0]


def test_a_small_table_of_the_heuristic_matches_evaluate_and_the_worlds(tmp_path):
    from uavsearch.env import worlds
    from uavsearch.episodes import family_records, worlds_of
    from uavsearch.evaluation.metrics import aggregate

    fb.main(["--policies", "h=heuristic", "--family", "family:test", "--episodes", "100", "--out", str(tmp_path)])
    data = json.loads((tmp_path / "metrics.json").read_text())
    (run,) = data["counts"]["h"]
    (every,) = run["all"].values()
    assert sum(every) == 100 and all(sum(sum(v) for v in groups.values()) == 100 for groups in run.values())
    (_, params, build, weights), = worlds_of("heuristic", ["family:test"], None)
    m = aggregate(family_records("family:test", params, build, weights, 100, 0), params)  # what `evaluate` reports
    assert every[0] == round(100 * m["success_rate"]) and every[1] == round(100 * m["collision_departure_rate"])
    # the held-out split flies world 10 i in episode i: each episode's groups are those of its world drawn alone
    import jax

    from uavsearch.evaluation.rollout import family_worlds

    family = worlds.Family()
    groups = fb.world_groups(family_worlds(jax.random.PRNGKey(0), family, "test", params, 100))
    assert {g: sum(sum(v) for v in run[g].values()) for g in groups} == {g: 100 for g in groups}
    for i in (0, 25, 50, 75):
        w = worlds.draw_many(jnp.asarray([10 * i], jnp.int32), family, family.env(params)).world
        count = int(np.sum(w.obstacle_valid))
        assert groups["team"][i] == f"{int(np.sum(w.active))} searchers"
        assert groups["evader"][i] == ("evasive" if bool(w.evasive[0]) else "random")
        lo, hi = (int(x) for x in groups["obstacles"][i].split("-"))
        assert lo <= count <= hi
    assert all(sum(run["team"][g]) == int(np.sum(groups["team"] == g)) for g in run["team"])
    table = (tmp_path / "table.md").read_text()
    assert "| every world | h (1) | 100 |" in table and "**evader**" in table and data["meta"]["commit"]


def test_what_it_refuses_is_named(tmp_path):
    with pytest.raises(SystemExit, match="family='S0' is not a family's split"):
        fb.main(["--policies", "h=heuristic", "--family", "S0", "--out", str(tmp_path)])
    with pytest.raises(SystemExit, match="policies='heuristic' must be LABEL=POLICY"):
        fb.main(["--policies", "heuristic", "--out", str(tmp_path)])
