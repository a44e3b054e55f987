"""The generalist table (`experiments/generalist.py`): team starts, the worst decile by hand, a small table, and
rows reused from an earlier table."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uavsearch.env import make
from uavsearch.episodes import evaluate_policy
from uavsearch.experiments import generalist


def test_team_starts_continue_s0s_and_s4s_grid():
    assert generalist.team_starts(3) == make("S0").starts
    assert generalist.team_starts(4) == make("S4").starts
    six = generalist.team_starts(6)
    assert len(set(six)) == 6 and six[:4] == make("S4").starts
    make("S0").replace(starts=six)  # clear of S0's obstacles: the parameters validate


def test_the_worst_decile_by_hand():
    success = np.zeros(40)  # 4 rounds over 20 worlds: world w's success is the mean of episodes w, w+20, ...
    success[[0, 20, 40 - 20 + 1, 3, 23, 5]] = 1.0
    worst, per_world = generalist.worst_decile(success, 20)
    expected = np.array([success[w::20].mean() for w in range(20)])
    np.testing.assert_allclose(per_world, expected)
    assert worst == pytest.approx(np.sort(expected)[:2].mean())
    with pytest.raises(ValueError, match="multiple of the split's 20 worlds"):
        generalist.worst_decile(success[:30], 20)


def test_a_small_table_with_the_heuristic(tmp_path):
    generalist.main(["--policies", "h=heuristic", "--worlds", "S0", "--family", "family:test", "--teams", "3",
                     "--episodes", "100", "--out", str(tmp_path)])  # fmt: skip
    data = json.loads((tmp_path / "metrics.json").read_text())
    (run,) = data["results"]["h"]
    assert run["S0 n=3"]["success_rate"] == run["S0"]["success_rate"]  # the same world and episodes
    fam = run["family:test"]
    assert len(fam["world_success"]) == 100 and fam["worst_decile_success"] <= fam["success_rate"]
    assert np.mean(fam["world_success"]) == pytest.approx(fam["success_rate"])
    table = (tmp_path / "table.md").read_text()
    assert "| h (1) |" in table and "family:test worst 10%" in table and data["meta"]["commit"]


def test_reuse_takes_only_what_was_flown_alike(tmp_path, monkeypatch):
    first, second, third = (tmp_path / n for n in ("first", "second", "third"))
    small = ["--worlds", "S0", "--teams", "3", "--episodes", "20"]
    generalist.main(["--policies", "h=heuristic", *small, "--out", str(first)])
    asked = []  # the package's files unchanged since (provenance.unchanged_since, tested there), whatever this tree
    monkeypatch.setattr(generalist, "unchanged_since", lambda commit, files: asked.append((commit, files)) or True)
    generalist.main(["--policies", "heur=heuristic", "r=random", *small, "--reuse", str(first), "--out", str(second)])
    old, new = (json.loads((d / "metrics.json").read_text()) for d in (first, second))
    assert new["results"]["heur"] == old["results"]["h"]  # taken, under its new label
    heur, rand = new["meta"]["rows"]
    assert heur["reused_from"] == str(first) and heur["commit"] == old["meta"]["rows"][0]["commit"]
    assert "reused_from" not in rand and rand["seconds"] > 0
    flown_alone = evaluate_policy("random", "S0", None, 20, 0)[0]
    assert new["results"]["r"][0]["S0"]["success_rate"] == flown_alone["success_rate"]
    assert "1 of the 2 policies were taken from" in (second / "table.md").read_text()
    assert asked == [(old["meta"]["rows"][0]["commit"], [generalist.PACKAGE_DIR])]  # a name: the package alone

    monkeypatch.setattr(generalist, "unchanged_since", lambda commit, files: False)  # code changed since: flown
    generalist.main(["--policies", "h=heuristic", *small, "--reuse", str(first), "--out", str(third)])
    (row,) = json.loads((third / "metrics.json").read_text())["meta"]["rows"]
    assert "reused_from" not in row
    monkeypatch.setattr(generalist, "unchanged_since", lambda commit, files: True)

    old["meta"]["rows"][0]["libraries"] = {**old["meta"]["rows"][0]["libraries"], "jax": "0.0"}
    (first / "metrics.json").write_text(json.dumps(old))  # other versions: flown again
    generalist.main(["--policies", "h=heuristic", *small, "--reuse", str(first), "--out", str(third)])
    (row,) = json.loads((third / "metrics.json").read_text())["meta"]["rows"]
    assert "reused_from" not in row
    assert generalist.earlier_rows(str(first), 40, 0, None) == {}  # other episodes: nothing to take
    assert generalist.earlier_rows(str(first), 20, 0, None)["heuristic"][0] == old["results"]["h"][0]
    with pytest.raises(SystemExit, match="reuse='nowhere' holds no metrics.json"):
        generalist.earlier_rows("nowhere", 20, 0, None)
