"""The reproduce plan, its statistics against hand computation and an independent bootstrap, its tables
from hand-made raw records, and the pipeline end to end on the quick budget."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import time

import numpy as np
import pytest

from uavsearch.experiments.reproduce import stats
from uavsearch.experiments.reproduce.cells import Budget
from uavsearch.experiments.reproduce.plan import Cell, cells
from uavsearch.experiments.reproduce.tables import table3, table5


def test_plans_name_their_cells_and_reject_bad_input():
    t5 = cells("table5", 2)
    assert [c.name for c in t5] == ["ablation1_evasive_s0", "ablation1_evasive_s1", "ablation2_evasive_s0",
                                    "ablation2_evasive_s1", "masac_evasive_s0", "masac_evasive_s1",
                                    "ngasac_evasive_s0", "ngasac_evasive_s1"]  # fmt: skip
    t3 = cells("table3", 3)
    assert len(t3) == 4 * 2 * 3 + 2 and Cell("ngasac", "random", 0, "paper") in t3  # + the paper's reading per evader
    every = cells("all", 3)
    assert set(t3) | set(t5) <= set(every) and len(every) == len(set(every))
    assert Cell("ngasac", "evasive", 0, "paper").config(1000).env_set == ("reward=paper",)
    with pytest.raises(ValueError, match="which='table9' is unknown"):
        cells("table9", 1)
    with pytest.raises(ValueError, match="seeds=0 must be > 0"):
        cells("table3", 0)
    t4 = cells("table4", 2)  # the S0-trained and the family-trained NGASAC, the latter with either critic
    assert [c.name for c in t4] == ["ngasac_evasive_s0", "ngasac_evasive_s1", "ngasac_family_s0", "ngasac_family_set_s0",
                                    "ngasac_family_s1", "ngasac_family_set_s1"]  # fmt: skip
    family, set_family = t4[2], t4[3]
    assert family.in_table4 and family.eval_evader == "evasive" and not Cell("masac", "evasive", 0).in_table4
    assert set_family.in_table4 and set_family.eval_evader == "evasive"
    budget = Budget(steps=1000, family_steps=3000, set_family_steps=2000)
    config = budget.config(family)
    assert (config.scenario, config.evader, config.actor, config.steps, config.set_critic) == (
        "family:train", None, "entity", 3000, False)  # fmt: skip
    config = budget.config(set_family)
    assert (config.scenario, config.actor, config.steps, config.set_critic) == ("family:train", "entity", 2000, True)
    assert budget.config(t4[0]).steps == 1000
    # the records made before a cell had a critic still name the paper's-critic cells; the set ones say so
    assert "critic" not in family.identity() and set_family.identity()["critic"] == "set"
    with pytest.raises(ValueError, match="critic='pooled' is unknown; valid: joint, set"):
        Cell("ngasac", "mixed", 0, world="family:train", critic="pooled")
    named = cells("table5", 2, names=("masac_evasive_s0", "ablation2_evasive_s1"))
    assert [c.name for c in named] == ["ablation2_evasive_s1", "masac_evasive_s0"]  # the plan's order
    with pytest.raises(ValueError, match="cells item 'ablation2_evasive_s2' is not in the plan of which='table5', seeds=2"):
        cells("table5", 2, names=("ablation2_evasive_s2",))


def test_iqm_and_probability_of_improvement_by_hand():
    assert stats.iqm_ci([1, 2, 3, 4, 5, 6, 7, 100])[0] == pytest.approx(4.5)  # the middle half: 3, 4, 5, 6
    assert stats.iqm_ci([0.9, 0.92, 0.95])[0] == pytest.approx(0.92333333)  # under four runs: the mean
    p, lo, hi = stats.probability_of_improvement([0.9, 0.92, 0.95], [0.8, 0.93, 0.7])
    assert p == pytest.approx(7 / 9)  # 2 + 2 + 3 of the 9 pairs
    assert stats.probability_of_improvement([0.5, 0.6], [0.5, 0.6])[0] == pytest.approx(0.5)  # 1 win, 1 loss, 2 ties
    assert lo <= p <= hi
    assert stats.iqm_ci([0.7, 0.7, 0.7]) == pytest.approx((0.7, 0.7, 0.7))


def test_the_statistics_are_rliables_own_bit_for_bit():
    """`stats.iqm` and `stats.improvement` stand in for rliable's functions inside the bootstraps: on runs of
    1-12 seeds, ties and repeated runs among them (as a bootstrap resample has), they give the same float."""
    from rliable import metrics

    rng = np.random.default_rng(0)
    for n in range(1, 13):
        for _ in range(40):
            x = rng.choice(np.round(rng.uniform(0.5, 1.0, 6), 2), (n, 1))  # few values: ties and repeats
            y = rng.choice(np.round(rng.uniform(0.5, 1.0, 6), 2), (int(rng.integers(1, 13)), 1))
            assert stats.iqm(x) == metrics.aggregate_iqm(x) and stats.improvement(x, y) == metrics.probability_of_improvement(x, y)
            assert stats.improvement(x, x) == metrics.probability_of_improvement(x, x) == 0.5
    u = rng.uniform(size=(11, 1))
    assert stats.iqm(u) == metrics.aggregate_iqm(u) != u.mean()


def test_iqm_interval_matches_an_independent_percentile_bootstrap():
    values = np.array([0.62, 0.71, 0.74, 0.78, 0.80, 0.83, 0.85, 0.88, 0.9, 0.97])
    rng = np.random.default_rng(1)

    def iqm(v):
        v = np.sort(v)
        return v[2:8].mean()  # 10 runs: trim 2 at each end (scipy's trim_mean(0.25) trims int(2.5) = 2)

    boot = [iqm(rng.choice(values, values.size)) for _ in range(20_000)]
    point, lo, hi = stats.iqm_ci(values)
    assert point == pytest.approx(iqm(values))
    assert lo == pytest.approx(np.percentile(boot, 2.5), abs=0.01) and hi == pytest.approx(np.percentile(boot, 97.5), abs=0.01)


def test_intervals_do_not_depend_on_numpys_global_state_and_leave_it_alone():
    """rliable resamples with np.random's global generator: two callers in different global states get
    the same intervals (interior percentiles of 10 runs, which a different resample would move), and
    each caller's own next draw is what it would have been."""
    values, other = np.linspace(0.6, 0.97, 10) ** 2, np.linspace(0.5, 0.9, 10)
    got = []
    for seed in (1, 2):
        np.random.seed(seed)
        got.append((stats.iqm_ci(values), stats.probability_of_improvement(values, other)))
        after = np.random.random()
        np.random.seed(seed)
        assert after == np.random.random()  # the global state is given back untouched
    assert got[0] == got[1]


def _record(path, cell: Cell, success: float, reward: float):
    """A raw record as cells.evaluate_cell writes it, with only the figures the test reads."""
    path.mkdir(parents=True, exist_ok=True)
    results = {"success_rate": success, "reward_mean": reward, "collision_departure_rate": 0.01}
    record = {"identity": {"cell": {"algo": cell.algo, "evader": cell.evader, "seed": cell.seed, "reading": cell.reading}},
              "results": results}  # fmt: skip
    (path / f"{cell.name}.json").write_text(json.dumps(record))


def test_tables_give_mean_sd_over_seeds_beside_the_paper(tmp_path):
    raw = tmp_path / "raw"
    for seed, success in enumerate((0.8, 1.0)):
        _record(raw, Cell("ngasac", "evasive", seed), success, 50.0 + seed)
        _record(raw, Cell("masac", "evasive", seed), success - 0.3, 40.0)
    _record(raw, Cell("ngasac", "evasive", 0, "paper"), 0.3, 10.0)
    (raw / "heuristic_evasive.json").write_text(json.dumps({"identity": {"policy": "heuristic"},
                                                            "scenarios": {"S0": {"success_rate": 0.939}}}))  # fmt: skip
    text, rows = table3(raw)
    head = next(line for line in text.splitlines() if line.startswith("| metric"))
    assert head == ("| metric | ngasac (ours, 2 seeds) | ngasac (paper) | masac (ours, 2 seeds) | masac (paper) | "
                    "ngasac, paper's reward (ours, 1 seed) | heuristic (ours) |")  # fmt: skip
    success = next(line for line in text.splitlines() if line.startswith("| success % |"))
    assert success == "| success % | 90.0 ± 14.1 | 77.4 | 60.0 ± 14.1 | 71.6 | 30.0 | 93.9 |"  # sd of 0.8, 1.0: 0.1414
    reward = next(line for line in text.splitlines() if line.startswith("| reward |"))
    assert reward.startswith("| reward | 50.50 ± 0.71 | — | 40.00 ± 0.00 | — |")
    assert "random evader" not in text  # no records, no table
    assert "P(ngasac's run succeeds more than the other's) [95% CI]: masac 1.00" in text
    row = next(r for r in rows if r["column"] == "ngasac" and r["metric"] == "success_rate")
    assert (row["unit"], row["seeds"], row["mean"], row["paper"]) == ("%", 2, pytest.approx(90.0), 77.4)  # the paper's units
    assert next(r for r in rows if r["column"] == "heuristic")["seeds"] is None
    assert table5(raw)[0].count("(ours, 2 seeds)") == 2


def test_quick_plan_end_to_end_and_a_rerun_trains_nothing_finished(tmp_path):
    """One seed, then two: the first seed's runs and raw records are reused untouched, the second's are made."""
    from uavsearch.experiments.reproduce.run import main

    out, runs = tmp_path / "out", tmp_path / "runs"
    args = ["table3", "--quick", "--algos", "mappo", "--out", str(out), "--runs", str(runs), "--no-progress"]
    main([*args, "--seeds", "1"])
    first = {p: p.stat().st_mtime_ns for p in [*runs.glob("*/checkpoints/last/meta.json"), *out.glob("raw/*.json"),
                                               *out.glob("checkpoints/*/checkpoint/*")]}  # fmt: skip
    assert sorted(d.name for d in (out / "checkpoints").iterdir()) == ["mappo_evasive_s0", "mappo_random_s0"]
    assert sorted(p.parent.parent.parent.name for p in first if runs in p.parents) == ["mappo_evasive_s0", "mappo_random_s0"]
    untrained = main([*args, "--seeds", "2", "--no-train"])
    assert [(c["cell"], c["status"]) for c in untrained["cells"]] == [
        ("mappo_evasive_s0", "done"), ("mappo_evasive_s1", "missing"), ("mappo_random_s0", "done"), ("mappo_random_s1", "missing")]
    assert not (runs / "mappo_evasive_s1").exists() and "(ours, 1 seed)" in (out / "table3.md").read_text()
    finished = main([*args, "--seeds", "2"])
    assert {p: p.stat().st_mtime_ns for p in first} == first  # nothing finished was trained or evaluated again
    for d in runs.iterdir():
        meta = json.loads((d / "checkpoints" / "last" / "meta.json").read_text())
        assert meta["finished"] and meta["step"] == 800, (d, meta)
    assert sorted(d.name for d in runs.iterdir()) == ["mappo_evasive_s0", "mappo_evasive_s1", "mappo_random_s0", "mappo_random_s1"]
    text = (out / "table3.md").read_text()
    assert text.count("| mappo (ours, 2 seeds) | mappo (paper) | heuristic (ours) |") == 2  # one table per evader
    assert (out / "table3.csv").read_text().startswith("table,setting,column,metric,unit,seeds,mean,sd,iqm,ci_low,ci_high,paper")
    plan = json.loads((out / "plan.json").read_text())
    assert [c["status"] for c in plan["cells"]] == ["done"] * 4
    readme = (out / "README.md").read_text()
    assert "| mappo_random_s1 | done | 800 |" in readme and "## Table 3" in readme and "![fig12.png](figures/fig12.png)" in readme
    figures = json.loads((out / "figures" / "figures.json").read_text())
    expected = {f"fig{n}.{ext}" for n in (8, 9, 10, 11, 12) for ext in ("png", "pdf")} | {"episode_random.gif", "episode_evasive.gif"}
    assert set(figures) == expected and all((out / "figures" / f).stat().st_size > 1000 for f in expected)
    assert figures["episode_evasive.gif"].startswith(f"{out}/checkpoints/mappo_evasive_s0")  # no NGASAC here: the first algorithm

    # Each cell's chosen checkpoint is kept beside the raw records, byte for byte, and flies as the record says.
    from uavsearch.algorithms.common.rundir import PolicySpec
    from uavsearch.experiments.reproduce.cells import _both_readings

    for cell in ("mappo_evasive_s0", "mappo_random_s1"):
        record = json.loads((out / "raw" / f"{cell}.json").read_text())
        spec = PolicySpec.parse(record["selection"]["chosen"])
        kept = out / "checkpoints" / cell
        source = spec.run.checkpoint(spec.checkpoint)
        assert sorted(p.name for p in (kept / "checkpoint").iterdir()) == sorted(p.name for p in source.iterdir())
        assert all((kept / "checkpoint" / p.name).read_bytes() == p.read_bytes() for p in source.iterdir())
        assert (kept / "config.json").read_bytes() == (runs / cell / "config.json").read_bytes()
        again = _both_readings(str(kept), "S0", cell.split("_")[1], record["identity"]["episodes"])
        assert {k: again[k] for k in ("success_rate", "reward_mean")} == {k: record["results"][k] for k in ("success_rate", "reward_mean")}

    # A fresh clone of the reproduction: the raw records and figures, not the runs. Nothing is trained,
    # evaluated or drawn again (the trajectory figures kept without their runs, the others from the same
    # records), and the tables are the same.
    from uavsearch.experiments.reproduce.cells import Budget, recorded
    from uavsearch.experiments.reproduce.run import QUICK_EPISODES

    shutil.move(runs, tmp_path / "elsewhere")
    kept = [*out.glob("raw/*.json"), *(out / "figures" / f for f in expected), *(out / "checkpoints").rglob("*")]
    stamps = {p: p.stat().st_mtime_ns for p in kept}
    for flags in (["--no-train"], []):
        clone = main([*args, "--seeds", "2", *flags])
        assert [c["status"] for c in clone["cells"]] == ["done"] * 4 and not runs.exists()
        assert {p: p.stat().st_mtime_ns for p in kept} == stamps and clone["tables"] == finished["tables"]
    assert json.loads((out / "figures" / "figures.json").read_text()) == figures

    # A cell trained again from an empty run directory: its records stand while it trains; then it trains from
    # the start, and the same seed at the same commit is the same run, so its records and kept checkpoint stand.
    (runs / "mappo_random_s1").mkdir(parents=True)
    training = main([*args, "--seeds", "2", "--no-train"])
    assert [c["status"] for c in training["cells"]] == ["done"] * 4 and training["tables"] == finished["tables"]
    assert training["cells"][3]["run"].startswith("training again here")
    again = main([*args, "--seeds", "2"])
    last = json.loads((runs / "mappo_random_s1" / "checkpoints" / "last" / "meta.json").read_text())
    assert last["finished"] and last["step"] == 800 and again["tables"] == finished["tables"]
    assert {p: p.stat().st_mtime_ns for p in kept} == stamps
    budget = Budget(quick=True, **QUICK_EPISODES)
    assert recorded(Cell("mappo", "random", 1), out / "raw", budget) is not None
    for other in (dataclasses.replace(budget, episodes=21), dataclasses.replace(budget, select_episodes=5)):
        assert recorded(Cell("mappo", "random", 1), out / "raw", other) is None  # another budget's record
    assert recorded(Cell("mappo", "random", 1), out / "raw", budget, table4=True) is None  # no Table 4 record


def test_the_committed_reproductions_records_still_stand_for_their_cells():
    """results/paper's raw records name their cells without `world` (made before the family cells): a fresh
    clone's `reproduce` keeps them instead of training those cells again."""
    import pathlib

    from uavsearch.experiments.reproduce.cells import Budget, recorded

    raw = pathlib.Path(__file__).resolve().parents[2] / "results" / "paper" / "raw"
    if not (raw / "ngasac_evasive_s0.json").exists():
        pytest.skip("no reproduction is committed under results/paper")
    assert "world" not in json.loads((raw / "ngasac_evasive_s0.json").read_text())["identity"]["cell"]
    assert recorded(Cell("ngasac", "evasive", 0), raw, Budget(), table4=True) is not None
    assert recorded(Cell("ngasac", "evasive", 0), raw, Budget(steps=400_000)) is None  # another budget's
    assert Cell("ngasac", "mixed", 0, world="family:train").identity()["world"] == "family:train"


def test_seed_groups_join_the_cells_that_differ_only_by_seed():
    from uavsearch.experiments.reproduce.plan import seed_groups

    groups = seed_groups(cells("table3", 2, algos=("ngasac",)))
    assert [g.name for g in groups] == ["ngasac_evasive_s0-1", "ngasac_evasive_s0_paper", "ngasac_random_s0-1",
                                        "ngasac_random_s0_paper"]  # fmt: skip
    assert [[c.name for c in g.cells] for g in groups][:2] == [["ngasac_evasive_s0", "ngasac_evasive_s1"],
                                                               ["ngasac_evasive_s0_paper"]]  # fmt: skip
    assert sorted(c for g in seed_groups(cells("all", 3)) for c in g.cells) == cells("all", 3)  # each cell once


@pytest.mark.slow  # 20-40 s; the seed groups themselves are `train --num-seeds`' (tests/test_cli.py)
def test_seeds_together_train_each_group_in_one_program_then_evaluate_every_cell(tmp_path):
    from uavsearch.algorithms.common.runner import group_size
    from uavsearch.experiments.reproduce.cells import Budget
    from uavsearch.experiments.reproduce.run import main, reproduce

    out, runs = tmp_path / "out", tmp_path / "runs"
    args = ["table3", "--quick", "--algos", "mappo", "--seeds", "2", "--seeds-together", "--out", str(out),
            "--runs", str(runs), "--no-progress"]  # fmt: skip
    result = main(args)
    assert [(g["cell"], g["status"], g["trained_together"]) for g in result["groups"]] == [
        ("mappo_evasive_s0-1", "done", [["mappo_evasive_s0", "mappo_evasive_s1"]]),
        ("mappo_random_s0-1", "done", [["mappo_random_s0", "mappo_random_s1"]])]
    assert [c["status"] for c in result["cells"]] == ["done"] * 4 and "(ours, 2 seeds)" in (out / "table3.md").read_text()
    metas = {d.name: json.loads((d / "checkpoints" / "last" / "meta.json").read_text()) for d in runs.iterdir()}
    assert {n: (m["step"], m["finished"], group_size(m["history"])) for n, m in metas.items()} == {
        n: (800, True, 2) for n in ("mappo_evasive_s0", "mappo_evasive_s1", "mappo_random_s0", "mappo_random_s1")}
    logs = [(runs / f"mappo_evasive_s{s}" / "metrics.jsonl").read_text() for s in (0, 1)]
    assert logs[0] != logs[1]  # two seeds, not one run twice
    stamps = {p: p.stat().st_mtime_ns for p in [*runs.glob("*/checkpoints/last/meta.json"), *out.glob("raw/*.json")]}
    again = main(args)
    assert [g["trained_together"] for g in again["groups"]] == [[], []]  # finished: nothing trains again
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert json.loads((out / "plan.json").read_text())["seeds_together"] is True
    with pytest.raises(ValueError, match="seeds_together applies to the local backend only"):
        reproduce("table3", out, runs, 2, Budget(quick=True), backend="ray", seeds_together=True)


def test_table4_gives_each_scenario_beside_the_paper_and_the_heuristic(tmp_path):
    from uavsearch.experiments.reproduce.plan import TABLE4_SCENARIOS
    from uavsearch.experiments.reproduce.tables import table4

    raw = tmp_path / "raw"
    raw.mkdir()
    for seed in (0, 1):
        cell = {"algo": "ngasac", "evader": "evasive", "seed": seed, "reading": "default"}
        scenarios = {s: {"success_rate": 0.5 + 0.1 * i + 0.1 * seed} for i, s in enumerate(TABLE4_SCENARIOS)}
        record = {"identity": {"of": {"cell": cell}, "table4_episodes": 100}, "scenarios": scenarios}
        (raw / f"ngasac_evasive_s{seed}_table4.json").write_text(json.dumps(record))
    _record(raw, Cell("ngasac", "evasive", 0), 0.99, 1.0)  # an S0 record: not a Table 4 one
    heuristic = {s: {"success_rate": 0.9} for s in TABLE4_SCENARIOS}
    (raw / "heuristic_evasive_table4.json").write_text(json.dumps({"identity": {}, "scenarios": heuristic}))
    text, _ = table4(raw)
    assert "| S0 (ours, 2 seeds) | S0 (paper) | S0 heuristic |" in text and "family-trained" not in text
    success = next(line for line in text.splitlines() if line.startswith("| success % |"))
    # S0: seeds 0.5, 0.6; S5: 1.0, 1.1 (rates as given); the paper's Table 4: 77.4 and 90
    assert success.startswith("| success % | 55.0 ± 7.1 | 77.4 | 90.0 |") and success.endswith("| 105.0 ± 7.1 | 90.0 | 90.0 |")
    for seed in (0, 1, 2):  # the family-trained cells: a block of their own below
        cell = dataclasses.asdict(Cell("ngasac", "mixed", seed, world="family:train"))
        scenarios = {s: {"success_rate": 0.3 + 0.1 * seed} for s in TABLE4_SCENARIOS}
        record = {"identity": {"of": {"cell": cell}, "table4_episodes": 100}, "scenarios": scenarios}
        (raw / f"ngasac_family_s{seed}_table4.json").write_text(json.dumps(record))
    text, rows = table4(raw)
    first, family = text.split("### Table 4, the family-trained NGASAC")
    assert "| S0 (ours, 2 seeds) |" in first and "| S0 (family, 3 seeds) | S0 (paper) | S0 heuristic |" in family
    success = next(line for line in family.splitlines() if line.startswith("| success % |"))
    assert success.startswith("| success % | 40.0 ± 10.0 | 77.4 | 90.0 |")  # seeds 0.3, 0.4, 0.5
    assert {r["column"] for r in rows if r["setting"] == "S2"} == {"S2", "S2 heuristic", "S2 (family)"}
    for seed in (0, 1):  # the set critic's family cells: a third block, apart from the paper's critic's
        cell = dataclasses.asdict(Cell("ngasac", "mixed", seed, world="family:train", critic="set"))
        scenarios = {s: {"success_rate": 0.7 + 0.2 * seed} for s in TABLE4_SCENARIOS}
        record = {"identity": {"of": {"cell": cell}, "table4_episodes": 100}, "scenarios": scenarios}
        (raw / f"ngasac_family_set_s{seed}_table4.json").write_text(json.dumps(record))
    text, rows = table4(raw)
    family, set_family = text.split("### Table 4, the family-trained NGASAC")[1:]
    assert "| S0 (family, 3 seeds) |" in family and set_family.startswith(" with the set critic")
    assert "| S0 (family, set critic, 2 seeds) | S0 (paper) | S0 heuristic |" in set_family
    success = next(line for line in set_family.splitlines() if line.startswith("| success % |"))
    assert success.startswith("| success % | 80.0 ± 14.1 | 77.4 | 90.0 |")  # seeds 0.7, 0.9
    assert {r["column"] for r in rows if r["setting"] == "S2"} == {"S2", "S2 heuristic", "S2 (family)", "S2 (family, set critic)"}


def _full_record(raw, cell: Cell, shift: float):
    """A raw record with every figure's keys; its chosen policy is the heuristic (no run needed to draw it)."""
    keys = ("reward_mean", "success_rate", "task_time_mean", "collision_departure_rate", "search_time_mean",
            "disappearance_time_mean")  # fmt: skip
    curve = [{"step": s, "eval/success_rate": 0.5 + shift, "eval/reward_mean": s / 100 + shift} for s in (0, 100, 200)]
    record = {"identity": {"cell": dataclasses.asdict(cell)}, "results": {k: 0.5 + shift for k in keys},
              "curve": curve, "selection": {"chosen": "heuristic"}}  # fmt: skip
    raw.mkdir(parents=True, exist_ok=True)
    (raw / f"{cell.name}.json").write_text(json.dumps(record))


def test_curve_band_is_mean_and_range_over_the_steps_every_seed_has():
    from uavsearch.experiments.reproduce.figures import curve_band

    records = [{"curve": [{"step": 0, "k": 1.0}, {"step": 10, "k": 3.0}, {"step": 20, "k": 5.0}]},
               {"curve": [{"step": 0, "k": 2.0}, {"step": 10, "k": 6.0}]}]  # fmt: skip
    steps, mean, lo, hi = curve_band(records, "k")
    assert steps.tolist() == [0, 10] and mean.tolist() == [1.5, 4.5] and lo.tolist() == [1.0, 3.0] and hi.tolist() == [2.0, 6.0]


def test_every_figure_of_the_raw_records_is_written_from_hand_made_ones(tmp_path):
    """Figures 8-11 and 14 need only raw records; the trajectories (12, 13, GIFs) are the end-to-end tests' part."""
    from uavsearch.experiments.reproduce.figures import write_figures

    raw, out = tmp_path / "raw", tmp_path / "out"
    for evader in ("random", "evasive"):
        for seed in (0, 1):
            for algo in ("ngasac", "masac", "mappo", "maddpg"):
                _full_record(raw, Cell(algo, evader, seed), 0.1 * seed)
    for seed in (0, 1):
        for algo in ("ablation1", "ablation2"):
            _full_record(raw, Cell(algo, "evasive", seed), 0.05)
    assert write_figures(raw, out, ["table5"]).keys() == {"fig14.png", "fig14.pdf"}
    sources = write_figures(raw, out, ["table3", "table4", "table5"], episodes=False)
    names = {f"fig{n}.{ext}" for n in (8, 9, 10, 11, 14) for ext in ("png", "pdf")}
    assert set(sources) == names
    for name in names:
        assert (out / "figures" / name).stat().st_size > 1000, name
    assert json.loads((out / "figures" / "figures.json").read_text()) == dict(sorted(sources.items()))
    drawn = {name: (out / "figures" / name).read_bytes() for name in names}
    stamps = {name: (out / "figures" / name).stat().st_mtime_ns for name in names}
    assert write_figures(raw, out, ["table3"], episodes=False) == {k: v for k, v in sources.items() if "14" not in k}
    assert {name: (out / "figures" / name).stat().st_mtime_ns for name in names} == stamps  # the same inputs: kept
    assert set(json.loads((out / "figures" / "figures.json").read_text())) == names  # the index never drops one
    time.sleep(1.1)  # a PDF's creation date counts seconds: a later second must not change the bytes
    for name in names - {"fig8.png"}:
        (out / "figures" / name).unlink()
    write_figures(raw, out, ["table3", "table5"], episodes=False)  # each figure short of a file is drawn again
    assert all((out / "figures" / name).read_bytes() == drawn[name] for name in names)  # the same records, the same files
    assert (out / "figures" / "fig8.png").stat().st_mtime_ns != stamps["fig8.png"]  # fig8.pdf was gone: both drawn
    stamps = {name: (out / "figures" / name).stat().st_mtime_ns for name in names}
    _full_record(raw, Cell("ablation1", "evasive", 1), 0.2)  # a record of Table 5 alone changes
    write_figures(raw, out, ["table3", "table5"], episodes=False)
    moved = {name for name in names if (out / "figures" / name).stat().st_mtime_ns != stamps[name]}
    assert moved == {"fig14.png", "fig14.pdf"} and (out / "figures" / "fig14.png").read_bytes() != drawn["fig14.png"]


@pytest.mark.slow
def test_quick_plan_of_everything_writes_every_table_and_figure(tmp_path):
    from uavsearch.experiments.reproduce.run import main

    out = tmp_path / "out"
    result = main(["all", "--quick", "--seeds", "1", "--out", str(out), "--runs", str(tmp_path / "runs"), "--no-progress"])
    assert {c["status"] for c in result["cells"]} == {"done"}
    for table in ("table3", "table4", "table5"):
        assert (out / f"{table}.md").stat().st_size > 0 and (out / f"{table}.csv").stat().st_size > 0
    expected = {f"fig{n}.{ext}" for n in range(8, 15) for ext in ("png", "pdf")} | {"episode_random.gif", "episode_evasive.gif"}
    assert set(json.loads((out / "figures" / "figures.json").read_text())) == expected
    assert all((out / "figures" / f).stat().st_size > 1000 for f in expected)
    # the family-trained policy with the set critic, kept beside the raw records
    assert result["figures"]["fig13.png"].startswith(f"{out}/checkpoints/ngasac_family_set_s0 ")


def _where(cell: Cell) -> dict:
    """A stand-in for a cell's work (module level, so a spawned worker can import it)."""
    time.sleep(1.0)  # long enough that every worker takes a task
    return {"cell": cell.name, "status": "done", "pid": os.getpid(), "seen": sorted(os.sched_getaffinity(0))}


def test_pinned_jobs_each_keep_to_their_own_share_of_the_cores(capsys):
    from uavsearch.experiments.reproduce.backends import core_groups, run_pinned

    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        pytest.skip(f"needs 2 cores, this process may use {len(cores)}")
    assert core_groups(2) == [cores[0::2], cores[1::2]] and core_groups(1) == [cores]
    tasks = [(Cell("mappo", "evasive", seed),) for seed in range(4)]
    statuses = run_pinned(_where, tasks, 2, announce=True)
    assert [s["cell"] for s in statuses] == [t[0].name for t in tasks]  # the tasks' order, whoever ran them
    lines = capsys.readouterr().err.splitlines()
    names = [line.split(": done (")[0] for line in lines]  # one line per task as it ends, counted
    assert sorted(names) == sorted(t[0].name for t in tasks)
    assert lines == [f"{name}: done ({n}/4)" for n, name in enumerate(names, 1)]
    assert all(s["cores"] == s["seen"] and s["cores"] in core_groups(2) for s in statuses)
    by_pid = {}
    for s in statuses:
        by_pid.setdefault(s["pid"], set()).add(tuple(s["cores"]))
    assert all(len(g) == 1 for g in by_pid.values())  # a worker keeps its cores
    assert len({next(iter(g)) for g in by_pid.values()}) == len(by_pid) <= 2  # no two workers share them


def test_a_failing_cell_is_tried_twice_then_reported_with_its_error():
    from uavsearch.experiments.reproduce.backends import with_retry

    calls = []

    def boom(cell):
        calls.append(cell.name)
        raise ValueError(f"boom {len(calls)}")

    status = with_retry(boom, Cell("mappo", "random", 1))
    assert calls == ["mappo_random_s1"] * 2
    assert {k: status[k] for k in ("cell", "status", "attempts", "error")} == {
        "cell": "mappo_random_s1", "status": "failed", "attempts": 2, "error": "ValueError: boom 2"}
    assert "ValueError: boom 2" in status["traceback"]


def test_bad_jobs_are_clear_errors(tmp_path):
    from uavsearch.experiments.reproduce.cells import Budget
    from uavsearch.experiments.reproduce.run import reproduce

    n = len(os.sched_getaffinity(0))
    with pytest.raises(ValueError, match=f"jobs={n + 1} must be between 1 and the {n} cores"):
        reproduce("table3", tmp_path / "out", tmp_path / "runs", 1, Budget(quick=True), jobs=n + 1)
    with pytest.raises(ValueError, match="jobs=2 applies to the local backend only"):
        reproduce("table3", tmp_path / "out", tmp_path / "runs", 1, Budget(quick=True), backend="ray", jobs=2)
    assert not (tmp_path / "runs").exists()


def test_the_plan_records_the_commit_it_started_at(tmp_path, monkeypatch):
    """The plan's own outputs may be tracked files (results/paper): writing them must not make its commit dirty."""
    from uavsearch.experiments.reproduce import run
    from uavsearch.experiments.reproduce.cells import Budget

    written, commits = [], []  # the outputs written so far (once there are any, the checkout reads dirty); the commits handed on
    monkeypatch.setattr(run, "git_commit", lambda: "abc1234" + ("+dirty" if written else ""))
    local = run.run_local

    def cells(tasks, jobs):  # each task's last item is the commit its cell's raw record names
        commits.extend(t[-1] for t in tasks)
        written.append("cells")
        return local(tasks, jobs)

    def heuristic(evader, raw, budget, commit, **_):
        commits.append(commit)
        written.append("evaluate_heuristic")

    monkeypatch.setattr(run, "run_local", cells)
    monkeypatch.setattr(run, "evaluate_heuristic", heuristic)
    for name in ("write_tables", "write_figures"):
        monkeypatch.setattr(run, name, lambda *a, name=name, **k: written.append(name) or {})
    run.reproduce("table3", tmp_path / "out", tmp_path / "runs", 1, Budget(quick=True), algos=("mappo",), train=False)
    plan = json.loads((tmp_path / "out" / "plan.json").read_text())
    assert written and plan["commit"] == "abc1234" and [c["status"] for c in plan["cells"]] == ["missing", "missing"]
    assert commits == ["abc1234"] * 4  # every raw record (2 cells, 2 heuristics) names the plan's commit, not one read after others wrote


def test_an_unknown_backend_is_a_clear_error(tmp_path):
    from uavsearch.experiments.reproduce.cells import Budget
    from uavsearch.experiments.reproduce.run import reproduce

    with pytest.raises(ValueError, match="backend='slurm' is unknown; valid: local, ray"):
        reproduce("table3", tmp_path / "out", tmp_path / "runs", 1, Budget(quick=True), backend="slurm")


@pytest.mark.slow
def test_the_ray_backend_lands_the_same_runs_and_tables_as_the_local_one(tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'uavsearch[ray]')")
    from uavsearch.experiments.reproduce.run import main

    try:
        ray.init(num_cpus=2, log_to_driver=False)
    except Exception as e:  # noqa: BLE001 - any failure to start is the reason to skip
        pytest.skip(f"Ray cannot start a local instance here: {type(e).__name__}: {e}")
    args = ["table3", "--quick", "--algos", "mappo", "--seeds", "1", "--no-progress"]
    try:
        local = main([*args, "--out", str(tmp_path / "local"), "--runs", str(tmp_path / "local_runs")])
        remote = main([*args, "--backend", "ray", "--out", str(tmp_path / "ray"), "--runs", str(tmp_path / "ray_runs")])
    finally:
        ray.shutdown()
    assert [s["status"] for s in remote["cells"]] == ["done", "done"] and remote["tables"] == local["tables"]
    for name in ("mappo_evasive_s0", "mappo_random_s0"):
        metas = [json.loads((tmp_path / d / name / "checkpoints" / "last" / "meta.json").read_text()) for d in ("local_runs", "ray_runs")]
        assert metas[0]["step"] == metas[1]["step"] == 800 and metas[1]["finished"]
        records = [json.loads((tmp_path / d / "raw" / f"{name}.json").read_text()) for d in ("local", "ray")]
        assert records[0]["results"] == records[1]["results"]


@pytest.mark.slow
def test_two_pinned_jobs_land_the_same_runs_and_tables_as_one(tmp_path):
    from uavsearch.experiments.reproduce.run import main

    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("needs 2 cores")
    args = ["table3", "--quick", "--algos", "mappo", "--seeds", "1", "--no-progress"]
    one = main([*args, "--out", str(tmp_path / "one"), "--runs", str(tmp_path / "one_runs")])
    two = main([*args, "--jobs", "2", "--out", str(tmp_path / "two"), "--runs", str(tmp_path / "two_runs")])
    assert [s["status"] for s in two["cells"]] == ["done", "done"] and two["tables"] == one["tables"]
    assert all(len(s["cores"]) == 1 for s in two["cells"])
    for name in ("mappo_evasive_s0", "mappo_random_s0"):
        records = [json.loads((tmp_path / d / "raw" / f"{name}.json").read_text()) for d in ("one", "two")]
        assert records[0]["results"] == records[1]["results"]


def test_verdicts_give_the_difference_and_its_direction_for_the_task():
    from uavsearch.experiments.reproduce.report import verdicts

    rows = [{"setting": "evasive", "column": "ngasac", "metric": "success_rate", "mean": "80.0", "paper": "77.4", "seeds": "3"},
            {"setting": "evasive", "column": "ngasac", "metric": "task_time_mean", "mean": "99.0", "paper": "95.19", "seeds": "1"},
            {"setting": "evasive", "column": "heuristic", "metric": "success_rate", "mean": "93.9", "paper": "", "seeds": ""},
            {"setting": "evasive", "column": "ngasac", "metric": "reward_mean", "mean": "80.0", "paper": "52.03", "seeds": "3"},
            {"setting": "random", "column": "ngasac", "metric": "task_time_mean", "mean": "95.22", "paper": "95.19", "seeds": "3"},
            {"setting": "random", "column": "masac", "metric": "task_time_mean", "mean": "95.17", "paper": "95.19", "seeds": "3"}]
    lines = verdicts(rows)
    assert lines[2:] == ["| evasive | ngasac | success % | 80.0 | 77.4 | +2.6 | better | 3 seeds |",
                         "| evasive | ngasac | task time s | 99.0 | 95.2 | +3.8 | worse | 1 seed |",
                         "| random | ngasac | task time s | 95.2 | 95.2 | +0.0 | equal | 3 seeds |",  # 0.03 apart: equal as shown
                         "| random | masac | task time s | 95.2 | 95.2 | +0.0 | equal | 3 seeds |"]  # fmt: skip
