"""The command line: the exact commands other work depends on, and clear errors on bad input."""

import dataclasses
import json

import imageio.v2 as imageio
import pytest

from tests.helpers import file_bytes
from uavsearch.algorithms.common.logger import read
from uavsearch.algorithms.common.rundir import RunDir
from uavsearch.bench.env_throughput import run as bench_run
from uavsearch.cli import main

KEYS = ("episodes reward_mean reward_std success_rate task_time_mean task_time_std collision_departure_rate "
        "search_time_mean search_time_std disappearance_time_mean disappearance_time_std").split()  # fmt: skip


def test_list(capsys):
    main(["list"])
    out = capsys.readouterr().out
    for word in ("S0", "S5", "random", "evasive", "heuristic"):
        assert word in out


def test_the_worlds_table_prints_n_a_where_a_world_defines_no_value(capsys):
    from uavsearch.cli import SIX_METRICS, _worlds_table

    never_lost = {k: 0.5 for _, k, _ in SIX_METRICS} | {"evader": "random", "disappearance_time_mean": None}
    _worlds_table({"S0": never_lost}, "t")
    row = next(line for line in capsys.readouterr().out.splitlines() if "S0" in line)
    assert [cell.strip() for cell in row.split("│")[1:-1]] == ["S0", "random", "50", "0.5", "0.5", "50", "0.5", "n/a"]


@pytest.mark.parametrize("policy", ["heuristic", "random"])
def test_evaluate_writes_the_documented_keys(tmp_path, capsys, policy):
    out = tmp_path / "m.json"
    main(["evaluate", "--policy", policy, "--scenario", "S0", "--evader", "evasive", "--episodes", "20", "--seed", "0", "--out", str(out)])
    m = json.loads(out.read_text())
    assert all(k in m for k in KEYS) and m["episodes"] == 20
    assert 0.0 <= m["success_rate"] <= 1.0 and m["meta"]["policy"] == policy
    assert "success_rate" in capsys.readouterr().out  # the table is printed too


def test_render_writes_gif_and_png(tmp_path):
    gif = tmp_path / "episode.gif"
    main(["render", "--policy", "heuristic", "--scenario", "S0", "--evader", "evasive", "--seed", "0", "--out", str(gif), "--every", "20"])
    assert gif.exists() and (tmp_path / "episode.png").exists()
    frames = imageio.mimread(gif)
    assert len(frames) >= 2 and frames[0].shape[2] == 3
    from PIL import Image, ImageSequence

    with Image.open(gif) as im:  # 10 frames a second: every frame's delay is 100 ms, as the file stores it
        assert [f.info["duration"] for f in ImageSequence.Iterator(im)] == [100] * len(frames)


def test_frames_drawn_on_one_figure_equal_a_figure_per_frame_and_the_png_has_its_legend():
    import matplotlib.pyplot as plt
    import numpy as np

    from uavsearch.env.render import render_frame
    from uavsearch.episodes import record_policy
    from uavsearch.plotting.trajectories import _history, draw_trajectory, gif_frames

    ep = record_policy("heuristic", "S0", "evasive", 0)
    states, params = ep["states"], ep["params"]
    positions, phases = _history(states)
    every = max(1, len(states) // 4)
    reused = gif_frames(states, params, every=every)
    idx = [*range(0, len(states), every)]
    idx += [len(states) - 1] if idx[-1] != len(states) - 1 else []
    fresh = [render_frame(states[k], params, (positions[: k + 1], phases[: k + 1])) for k in idx]
    assert len(reused) == len(fresh) >= 3
    for a, b in zip(reused, fresh):
        np.testing.assert_array_equal(a, b)
    fig, ax = plt.subplots()
    draw_trajectory(ax, states, params)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "searcher start" in labels and "evader, last position (white: unfound)" in labels
    starts = [line for line in ax.lines if line.get_marker() == "o"]
    assert len(starts) == 1 and np.array_equal(np.asarray(starts[0].get_xydata()), positions[0])
    plt.close(fig)


@pytest.mark.parametrize(
    "argv,message",
    [
        (["evaluate", "--episodes", "0"], "episodes=0 must be > 0"),
        (["evaluate", "--policy", "nope"], "policy='nope' is unknown"),
        (["evaluate", "--scenario", "S9"], "scenario='S9' is unknown"),
        (["render", "--evader", "slow"], "evader='slow' is unknown"),
    ],
)
def test_bad_input_fails_clearly(argv, message):
    with pytest.raises(SystemExit, match=message):
        main(argv)


def test_bench_json_keys_and_ratio():
    res = bench_run(num_envs=4, steps=5, single_steps=5, mpe_steps=50, repeats=1)
    for k in ("single_env_steps_per_s", "vmapped_env_steps_per_s", "num_envs", "mpe2_env_steps_per_s", "ratio_vs_mpe2"):
        assert k in res
    assert res["num_envs"] == 4 and res["vmapped_env_steps_per_s"] > 0
    assert abs(res["ratio_vs_mpe2"] - res["vmapped_env_steps_per_s"] / res["mpe2_env_steps_per_s"]) < 1e-9


# tests/helpers.py's tiny MASAC: the trainer (and its compilations) the contract tests use
TRAIN_TINY = ["--steps", "216", "--buffer-size", "400", "--batch-size", "16", "--hidden", "16", "--gat-features", "4",
              "--eval-every", "108", "--eval-episodes", "2", "--no-progress", "--no-tensorboard"]  # fmt: skip


@pytest.mark.parametrize(
    "args,message",
    [(["--algo", "sac"], "--algo='sac' is unknown; valid: ngasac"), (["--steps", "-5"], "steps=-5 must be > 0"),
     (["--tau", "2.0"], "tau=2.0 must lie in"), (["--algo", "masac", "--batch-size", "900", "--buffer-size", "100"], "batch_size=900"),
     (["--algo", "ngasac", "--clip", "0.3"], "--clip=0.3 applies to mappo, not to ngasac"),
     (["--algo", "mappo", "--tau", "0.1"], "--tau=0.1 applies to ngasac, ablation1, ablation2, masac, maddpg, not to mappo"),
     (["--num-seeds", "0"], "--num-seeds=0 must be >= 1"),
     (["--num-seeds", "2", "--from", "best"], "--from='best' goes on from one run's checkpoint: with --num-seeds=2")],
)  # fmt: skip
def test_train_bad_input_fails_clearly_and_touches_nothing(tmp_path, capsys, args, message):
    run = tmp_path / "run"
    with pytest.raises(SystemExit) as e:
        main(["train", *args, "--run-dir", str(run)])
    assert message in str(e.value)
    assert not run.exists()


def test_train_help_lists_every_algorithm_and_option(capsys):
    from uavsearch.algorithms.registry import TRAINERS

    with pytest.raises(SystemExit) as e:
        main(["train", "--help"])
    assert e.value.code == 0
    out = " ".join(capsys.readouterr().out.split())  # rich wraps long lines
    for algo, (cls, _) in TRAINERS.items():
        assert algo in out
        for f in dataclasses.fields(cls):
            assert f"--{f.name.replace('_', '-')}" in out, (algo, f.name)
    assert "--noise-std" in out and "--value-clip" in out and "only mappo" in out and "--run-dir" in out


def test_train_then_evaluate_and_render_the_run(tmp_path, capsys):
    run = tmp_path / "run"
    main(["train", "--algo", "masac", *TRAIN_TINY, "--run-dir", str(run)])
    assert (run / "checkpoints" / "best" / "state.npz").exists() and (run / "checkpoints" / "last" / "meta.json").exists()
    with pytest.raises(SystemExit) as e:  # the same directory with another config
        main(["train", "--algo", "masac", *TRAIN_TINY[:-4], "--eval-episodes", "5", "--no-progress", "--run-dir", str(run)])
    assert "holds another config (eval_episodes: 2 there, 5 here)" in str(e.value)
    for spec in (str(run), f"{run}:last"):
        out = tmp_path / "m.json"
        main(["evaluate", "--policy", spec, "--episodes", "8", "--out", str(out)])
        assert json.loads(out.read_text())["episodes"] == 8
    # a 3-searcher policy flies S4's four searchers (searcher 4 uses actor 1, observing 2 teammates), with a warning
    capsys.readouterr()
    main(["evaluate", "--policy", str(run), "--scenario", "S4", "--episodes", "4"])
    assert capsys.readouterr().err == (f"warning: policy {str(run)!r} was trained with 3 searchers and flies 4 here "
                                       f"(searcher i uses actor i mod 3): outside what it was trained on\n")  # fmt: skip
    for m, starts, noun in ((1, "[[80, 80]]", "searcher"), (2, "[[80, 80], [100, 100]]", "searchers")):
        world = tmp_path / f"team_{m}.yaml"
        world.write_text(f"starts: {starts}\n")
        with pytest.raises(SystemExit) as e:
            main(["evaluate", "--policy", str(run), "--scenario", str(world), "--episodes", "4"])
        assert str(e.value.code) == (f"error: policy={str(run)!r} was trained with 3 searchers and observes 2 teammates; "
                                     f"this world has {m} {noun}, so it needs at least 3")  # fmt: skip
    main(["render", "--policy", str(run), "--out", str(tmp_path / "e.gif"), "--every", "30"])
    assert (tmp_path / "e.gif").exists()
    with pytest.raises(SystemExit, match="no last checkpoint|neither a policy name"):
        main(["evaluate", "--policy", str(tmp_path / "nothing"), "--episodes", "2"])


def test_train_num_seeds_trains_each_seed_into_its_own_run_dir_and_reruns_as_a_no_op(tmp_path, capsys):
    """`--num-seeds 2 --seed 3`: seeds 3 and 4 in one program, each a finished run in RUN_DIR/seed_S whose config
    names its seed and whose history says it trained in a group; a rerun changes nothing."""
    run = tmp_path / "run"
    argv = ["train", "--algo", "masac", *TRAIN_TINY, "--num-seeds", "2", "--seed", "3", "--run-dir", str(run)]
    main(argv)
    assert sorted(p.name for p in run.iterdir()) == ["seed_3", "seed_4"]
    for seed in (3, 4):
        assert json.loads((run / f"seed_{seed}" / "config.json").read_text())["seed"] == seed
        meta = RunDir(run / f"seed_{seed}").last_meta()
        assert meta["finished"] and meta["step"] == 216
        assert any(h["event"] == "trained with 2 runs in one vmapped program" for h in meta["history"])
    logs = [[{k: v for k, v in r.items() if k != "train/steps_per_s"} for r in read(run / f"seed_{s}")] for s in (3, 4)]
    assert len(logs[0]) == len(logs[1]) > 0 and logs[0] != logs[1]  # two seeds, not one run written twice
    capsys.readouterr()
    before = file_bytes(run)
    main(argv)
    assert "every seed's run (3, 4) is finished; nothing to do" in capsys.readouterr().out
    assert file_bytes(run) == before


def test_a_finished_run_is_a_no_op_and_a_damaged_checkpoint_is_named(tmp_path, capsys):
    """Rerunning a finished training says so (rc 0); a truncated checkpoints/last is named with the run's intact
    checkpoints by train (resume) and evaluate, which change nothing; `--from` then goes on from one."""
    run = tmp_path / "run"
    argv = ["train", "--algo", "masac", *TRAIN_TINY, "--run-dir", str(run)]
    main(argv)
    capsys.readouterr()
    before = file_bytes(run)
    main(argv)
    assert "holds this config's finished run (216 steps); nothing to do" in capsys.readouterr().out
    assert file_bytes(run) == before
    meta = run / "checkpoints" / "last" / "meta.json"
    meta.write_text(meta.read_text().replace('"finished": true', '"finished": false'))  # stopped before its end
    state = run / "checkpoints" / "last" / "state.npz"
    state.write_bytes(state.read_bytes()[: state.stat().st_size // 2])  # a copy cut short
    before = file_bytes(run)
    for command in (argv, ["evaluate", "--policy", f"{run}:last", "--episodes", "2"]):
        with pytest.raises(SystemExit) as e:
            main(command)
        message = str(e.value.code)
        assert f"checkpoint file {str(state)!r} is damaged (BadZipFile" in message and "nothing was changed" in message
        assert "best (step 108)" in message and "step_216 (step 216)" in message and "\n" not in message
        assert file_bytes(run) == before
    with pytest.raises(SystemExit, match="rerun with --from best or --from step_216"):
        main(argv)
    main([*argv, "--from", "step_108"])
    meta_after = json.loads(meta.read_text())
    assert meta_after["finished"] and meta_after["step"] == 216
    assert meta_after["history"][0]["event"].startswith("restarted from step_108")
    assert (run / "checkpoints" / "last.damaged" / "state.npz").read_bytes() == before[state]  # kept, not lost
    capsys.readouterr()
    main([*argv, "--from", "best"])  # finished now: nothing to go on from, nothing done
    assert "finished run (216 steps); nothing to do" in capsys.readouterr().out
