"""The report tools read what they are given: table3's cells come from the reports' metrics.json."""

from __future__ import annotations

import json

from uavsearch.experiments.table3 import table


def _report(path, algo, success, reward):
    ours = {"reward_mean": reward, "reward_std": 1.5, "success_rate": success, "task_time_mean": 100.0,
            "task_time_std": 2.0, "collision_departure_rate": 0.05, "search_time_mean": None,
            "search_time_std": None, "disappearance_time_mean": 10.0, "disappearance_time_std": 1.0}  # fmt: skip
    heuristic = {**ours, "success_rate": 0.9}
    meta = {"best_checkpoint_step": 10, "train_steps": 20, "eval_episodes": 1000, "eval_seed": 0, "train_commits": ["abc"],
            "train_wall_clock_s": 120.0, "train_machine": "m", "train_command": "uavsearch train"}  # fmt: skip
    path.mkdir()
    (path / "metrics.json").write_text(json.dumps({"results": {algo: ours, "heuristic": heuristic},
                                                   "paper": {"success": [77.4, None]}, "meta": meta}))  # fmt: skip


def test_table3_puts_each_reports_numbers_in_its_columns(tmp_path):
    _report(tmp_path / "a", "ngasac", 0.274, 63.27)
    _report(tmp_path / "b", "mappo", 0.439, 52.39)
    lines = table([tmp_path / "a", tmp_path / "b"]).splitlines()
    assert lines[0] == "| metric | ngasac (ours) | ngasac (paper) | mappo (ours) | mappo (paper) | heuristic (ours) |"
    assert lines[2] == "| reward | 63.27 ± 1.50 | — | 52.39 ± 1.50 | — | 63.27 ± 1.50 |"
    assert lines[3] == "| success % | 27.4 | 77.4 | 43.9 | 77.4 | 90.0 |"
    assert lines[6] == "| search time s | n/a | — | n/a | — | n/a |"
