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
    assert lines[3] == "| reward (paper's reading) | n/a | — | n/a | — | n/a |"  # reports made before it was counted
    assert lines[4] == "| success % | 27.4 | 77.4 | 43.9 | 77.4 | 90.0 |"
    assert lines[7] == "| search time s | n/a | — | n/a | — | n/a |"


def _evals(pairs):
    """Metrics records with one evaluation each, (step, success, reward), and a training record between."""
    out = []
    for step, success, reward in pairs:
        out.append({"step": step - 1, "train/return": 0.0})
        out.append({"step": step, "eval/success_rate": success, "eval/reward_mean": reward})
    return out


def test_reward_screen_figures_by_hand():
    from uavsearch.experiments.reward_screen import LAST, seed_average, seed_figures

    success = [0.1 * k for k in range(12)]  # 0.0 ... 1.1, last 10 are 0.2 ... 1.1
    f = seed_figures(_evals([(10 * (k + 1), s, 1.0) for k, s in enumerate(success)]))
    assert LAST == 10
    assert abs(f["mean"] - 0.55) < 1e-12 and abs(f["late"] - 0.65) < 1e-12
    assert abs(f["best"] - 1.1) < 1e-12 and f["best_step"] == 120 and f["steps"] == 120
    # seeds averaged only where both reached: seed b stops at step 20
    avg = seed_average([_evals([(10, 0.2, 4.0), (20, 0.4, 6.0), (30, 1.0, 0.0)]), _evals([(10, 0.6, 2.0), (20, 0.0, 0.0)])])
    assert [r["step"] for r in avg] == [10, 20]
    assert abs(avg[0]["eval/success_rate"] - 0.4) < 1e-12 and abs(avg[1]["eval/reward_mean"] - 3.0) < 1e-12


def test_reward_screen_table_and_variants(tmp_path):
    import pytest

    from uavsearch.experiments.reward_screen import main, parse_variants, split_settings, table

    assert parse_variants(["paper=", "m2=area_unit=m2,approach_reward=linear"]) == {
        "paper": (), "m2": ("area_unit=m2", "approach_reward=linear")}  # fmt: skip
    for bad in (["m2"], ["=area_unit=m2"], ["a=", "a=area_unit=m2"]):
        with pytest.raises(ValueError, match="variants"):
            parse_variants(bad)
    with pytest.raises(SystemExit, match="NAME="):
        main(["--variants", "nosettings", "--out", "unused"])
    with pytest.raises(SystemExit, match="'nokey' is not an EnvParams field"):
        main(["--variants", "x=nokey=1", "--runs-dir", str(tmp_path / "runs"), "--out", str(tmp_path / "out")])
    assert not (tmp_path / "runs").exists() and not (tmp_path / "out").exists()
    # a key naming a config field sets it, typed by its declaration; any other is an env_set item
    assert split_settings("mappo", ("imitation=dagger", "c2=3", "actor_warmup=5e4", "lr_actor=1e-4")) == (
        {"imitation": "dagger", "actor_warmup": 50000, "lr_actor": 1e-4}, ("c2=3",))  # fmt: skip
    with pytest.raises(ValueError, match="variants actor_warmup='1.5' must be an integer"):
        split_settings("ngasac", ("actor_warmup=1.5",))
    seeds = {0: {"mean": 0.2, "late": 0.3, "best": 0.5, "best_step": 40}, 1: {"mean": 0.4, "late": 0.5, "best": 0.7, "best_step": 90}}
    row = table({"m2": {"env_set": ["area_unit=m2"], "seeds": seeds}}).splitlines()[2]
    # mean 30% with sd over seeds sqrt(((0.2-0.3)^2 + (0.4-0.3)^2) / 1) = 14.1%; late 40 +- 14.1; best of seed 1
    assert row == "| m2 | area_unit=m2 | 2 | 30.0 ± 14.1% | 40.0 ± 14.1% | 70% (s1, 90) | s0: 20 / 30%; s1: 40 / 50% |"


def test_seeds_table_gives_mean_and_sd_over_seeds(tmp_path):
    from uavsearch.experiments.seeds_table import table as seeds_table

    for seed, (chosen, last) in enumerate([(0.7, 0.6), (0.9, 0.8)]):
        d = tmp_path / f"s{seed}"
        d.mkdir()
        res = {"mappo": {"success_rate": chosen, "losses_per_found_episode": 1.0 + seed},
               "mappo (last)": {"success_rate": last}, "heuristic": {"success_rate": 0.94}}  # fmt: skip
        (d / "metrics.json").write_text(json.dumps({"results": res, "meta": {"eval_episodes": 1000}}))
        (d / "config.json").write_text(json.dumps({"seed": seed}))
    lines = seeds_table([tmp_path / "s0", tmp_path / "s1"]).splitlines()
    assert lines[0] == "| figure | mappo, chosen checkpoint | mappo, last checkpoint | heuristic |"
    # mean 80 %, sample sd of (70, 90) = 14.1; last: 70 ± 14.1
    assert lines[2] == "| success % | 80.0 ± 14.1 | 70.0 ± 14.1 | 94.0 |"
    assert lines[7] == "| losses per found episode | 1.5 ± 0.7 | n/a | n/a |"
    for seed in (0, 1):  # with the imitated start in every report, it gets its own column
        d = tmp_path / f"s{seed}"
        data = json.loads((d / "metrics.json").read_text())
        data["results"]["mappo (start)"] = {"success_rate": 0.9 + 0.02 * seed}
        (d / "metrics.json").write_text(json.dumps(data))
    lines = seeds_table([tmp_path / "s0", tmp_path / "s1"]).splitlines()
    assert lines[0] == "| figure | mappo, chosen checkpoint | mappo, last checkpoint | mappo, imitated start | heuristic |"
    assert lines[2] == "| success % | 80.0 ± 14.1 | 70.0 ± 14.1 | 91.0 ± 1.4 | 94.0 |"


def test_report_train_command_names_every_changed_field():
    from uavsearch.experiments.report_run import train_command

    config = {"algo": "mappo", "scenario": "S0", "evader": "evasive", "steps": 500_000, "seed": 2, "imitation": "dagger",
              "actor_warmup": 50_000, "lr_actor": 3e-4, "value_norm": True, "env_set": ["c2=3"]}  # fmt: skip
    assert train_command(config, "runs/x") == ("uavsearch train --algo mappo --scenario S0 --evader evasive --steps 500000 "
                                               "--imitation dagger --actor-warmup 50000 --seed 2 --run-dir runs/x --env-set c2=3")  # fmt: skip


def test_report_train_command_of_a_grouped_seed_is_the_num_seeds_command(tmp_path):
    from uavsearch.experiments.report_run import train_command

    for s in (3, 4):
        (tmp_path / "r" / f"seed_{s}").mkdir(parents=True)
    config = {"algo": "ngasac", "scenario": "S0", "evader": "random", "steps": 500_000, "seed": 4, "num_envs": 4}
    grouped = [{"step": 0, "event": "trained with 2 runs in one vmapped program"}]
    run = str(tmp_path / "r" / "seed_4")
    assert train_command(config, run, grouped) == ("uavsearch train --algo ngasac --scenario S0 --evader random --steps "
                                                   f"500000 --num-envs 4 --num-seeds 2 --seed 3 --run-dir {tmp_path / 'r'}")
    assert train_command(config, run) == ("uavsearch train --algo ngasac --scenario S0 --evader random --steps 500000 "
                                          f"--num-envs 4 --seed 4 --run-dir {run}")  # trained alone


def test_a_report_keeps_the_checkpoint_it_chose_and_flies_as_it_reports(tmp_path):
    """report_run copies the checkpoint it chose into OUT/checkpoint with the run's config, byte for byte, so OUT
    is a policy whose success and reward on the report's episodes are the report's own; keeping it again
    rewrites nothing."""
    from tests.helpers import tiny_trainer

    from uavsearch.algorithms.common.rundir import PolicySpec, keep_chosen
    from uavsearch.algorithms.common.runner import train_run
    from uavsearch.episodes import evaluate_both_readings
    from uavsearch.experiments.report_run import main

    run, out = tmp_path / "run", tmp_path / "report"
    train_run(tiny_trainer("mappo"), run, 0, progress=False, tensorboard=False)
    main(["--run", str(run), "--out", str(out), "--episodes", "4", "--select-episodes", "4"])
    metrics = json.loads((out / "metrics.json").read_text())
    chosen = metrics["meta"]["selection"]["chosen"]
    spec = PolicySpec.parse(chosen)
    source = spec.run.checkpoint(spec.checkpoint)
    kept = sorted((out / "checkpoint").iterdir())
    assert [p.name for p in kept] == sorted(p.name for p in source.iterdir()) and kept
    assert all(p.read_bytes() == (source / p.name).read_bytes() for p in kept)
    assert (out / "config.json").read_bytes() == (run / "config.json").read_bytes()
    config = json.loads((run / "config.json").read_text())
    again, _ = evaluate_both_readings(str(out), config["scenario"], config.get("evader"), 4, 0)
    ours = metrics["results"]["mappo"]
    assert (again["success_rate"], again["reward_mean"]) == (ours["success_rate"], ours["reward_mean"])
    stamps = {p: p.stat().st_mtime_ns for p in kept}
    assert keep_chosen(chosen, out) == out and {p: p.stat().st_mtime_ns for p in kept} == stamps
