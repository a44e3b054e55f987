"""Bad input as a user types it: one line naming the key, the value and the file, no traceback, nothing written.

Each case runs `uavsearch.cli.main` in this process (its SystemExit carries the message Python prints
as the command's only stderr line, exit code 1); `test_a_bad_map_exits_1_with_one_line` checks that
through a real process once.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import typing

import pytest

from tests.helpers import file_bytes
from uavsearch.cli import main
from uavsearch.env.fieldcheck import field_errors
from uavsearch.env.make import make, unread_changes
from uavsearch.env.params import EnvParams, RandomObstacles

S0_STARTS = "starts: [[80, 80], [80, 100], [100, 80]]\n"


def _fails(argv, tmp_path) -> str:
    """The message of a command that must fail having written nothing under tmp_path."""
    before = file_bytes(tmp_path)
    with pytest.raises(SystemExit) as e:
        main(argv)
    message = str(e.value.code)
    assert isinstance(e.value.code, str) and message.startswith("error: ") and "\n" not in message, message
    assert "Traceback" not in message
    assert file_bytes(tmp_path) == before
    return message


MAPS = [  # (map text, what the message must hold besides the file)
    ("radar_rays: 0\n", "radar_rays=0 must be >= 1"),
    ("monitor_steps: 0\n", "monitor_steps=0 must be >= 1"),
    ("start_heading: .nan\n", "start_heading=nan must be a finite number"),
    ("accel_max: -1\n", "accel_max=-1.0 must be > 0"),
    ("sensing_radius: .inf\n", "sensing_radius=inf must be a finite number"),
    ("max_steps: 0\n", "max_steps=0 must be >= 1"),
    ("visit_count_bits: 17\n", "visit_count_bits=17 must be >= 0 and <= 16"),
    ("speed_min: 12\n", "speed_min=12.0 must be < speed_max=11.0"),
    ("random_obstacles: {count: 0}\n", "random_obstacles.count=0 must be >= 1"),
    ("max_steps: 50\nevader: random\nmax_steps: 60\n", "line 3, column 1: key 'max_steps' is given twice (first on line 1)"),
    ("obstacles: [[950, 950, 1050, 1020]]\n", "obstacles[0]=(950.0, 950.0, 1050.0, 1020.0) lies outside the area"),
    ("obstacles: [[300, 300, 400, 400], [350, 350, 450, 450]]\n", "obstacles[1]=(350.0, 350.0, 450.0, 450.0) overlaps obstacles[0]"),
    ("obstacles: [[300, 300, 400, 400]\nmax_steps: 10\n",
     "line 2, column 1: expected ',' or ']', but got '<scalar>' (while parsing a flow sequence at line 1, column 12)"),
    ("evader: sneaky\n", "evader='sneaky' must be one of"),
]  # fmt: skip


@pytest.mark.parametrize("text,expected", MAPS)
@pytest.mark.parametrize("command", ["evaluate", "render"])
def test_a_bad_map_names_the_file_key_and_value(tmp_path, command, text, expected):
    path = tmp_path / "my_map.yaml"
    path.write_text(text)
    out = ["--out", str(tmp_path / "x.json" if command == "evaluate" else tmp_path / "x.gif")]
    message = _fails([command, "--scenario", str(path), *out], tmp_path)
    assert f"map file={str(path)!r}: " in message and expected in message, message


def test_a_repeated_json_key_is_an_error(tmp_path):
    path = tmp_path / "m.json"
    path.write_text('{"max_steps": 3, "max_steps": 4}')
    assert "key 'max_steps' is given twice" in _fails(["evaluate", "--scenario", str(path)], tmp_path)


@pytest.mark.parametrize("item,expected", [
    ("radar_rays=0", "radar_rays=0 must be >= 1"), ("monitor_steps=0", "monitor_steps=0 must be >= 1"),
    ("start_heading=nan", "start_heading=nan must be a finite number"), ("accel_max=-1", "accel_max=-1.0 must be > 0"),
    ("c2=inf", "c2=inf must be a finite number"), ("radar_rays=2.5", "radar_rays='2.5' must be an integer"),
])  # fmt: skip
def test_a_bad_env_set_value_stops_train_before_anything_is_written(tmp_path, item, expected):
    run = tmp_path / "run"
    message = _fails(["train", "--env-set", item, "--run-dir", str(run), "--no-progress"], tmp_path)
    assert expected in message and not run.exists()


def test_a_bad_map_exits_1_with_one_line(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("radar_rays: 0\n")
    done = subprocess.run([sys.executable, "-m", "uavsearch.cli", "evaluate", "--scenario", str(path)],
                          capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 1 and done.stdout == ""
    assert done.stderr == f"error: map file={str(path)!r}: radar_rays=0 must be >= 1\n"


def test_every_numeric_field_is_checked_by_its_declaration():
    """Every float field of EnvParams (and of its random-obstacle block) refuses NaN and infinity, every int field a
    fraction, and each one its declared bounds (a value just past each bound), so no field is left unchecked."""
    from uavsearch.env.fieldcheck import split_hint

    for cls, base in ((EnvParams, make("S0")), (RandomObstacles, RandomObstacles())):
        hints, declared = typing.get_type_hints(cls), typing.get_type_hints(cls, include_extras=True)
        for f in dataclasses.fields(cls):
            kind, _, bound = split_hint(declared[f.name])
            if kind not in (int, float):
                continue
            bad = [math.nan, math.inf] if kind is float else [1.5]
            if bound is not None:
                step = 1 if kind is int else 1e-3  # just past each bound: an exclusive one itself
                bad += [b for b in (bound.gt, bound.lt) if b is not None]
                bad += [bound.ge - step] if bound.ge is not None else []
                bad += [bound.le + step] if bound.le is not None else []
            for value in bad:
                errors = field_errors(dataclasses.replace(base, **{f.name: value}))
                assert any(e.startswith(f"{f.name}={value!r} must") for e in errors), (f.name, value, hints[f.name])
    assert field_errors(make("S0")) == [] and field_errors(make("S3")) == [] and field_errors(make("S5")) == []


def test_an_override_of_another_reading_warns_that_it_changes_nothing(tmp_path):
    assert unread_changes("S0", None, c2=1e30) == [
        "c2 only matters under reward=paper (here reward=aligned): it changes nothing"]
    assert unread_changes("S0", None, c2=1e30, reward="paper") == []
    assert unread_changes("S0", None, shaping_detect=1.0, reward="paper") == [
        "shaping_detect only matters under reward=aligned (here reward=paper): it changes nothing"]
    path = tmp_path / "m.yaml"
    path.write_text(S0_STARTS + "c4: 3\nmax_steps: 40\n")
    assert unread_changes(str(path)) == ["c4 only matters under reward=paper (here reward=aligned): it changes nothing"]
    # a family's overrides are read against the rules its worlds share (its reading is S0's)
    assert unread_changes("family:train", None, obs_obstacles=4) == []
    assert unread_changes("family:train", None, c2=1e30) == [
        "c2 only matters under reward=paper (here reward=aligned): it changes nothing"]
    with pytest.raises(ValueError, match="size_m=1.0: 'size_m' is not an EnvParams field"):
        unread_changes("family:train", None, size_m=1.0)


def test_evaluate_prints_the_warning_and_goes_on(tmp_path, capsys):
    path = tmp_path / "m.yaml"
    path.write_text(S0_STARTS + "r_success: 1e30\n")
    main(["evaluate", "--policy", "heuristic", "--scenario", str(path), "--episodes", "2"])
    err = capsys.readouterr().err
    assert err == "warning: r_success only matters under reward=paper (here reward=aligned): it changes nothing\n"


def test_top_level_help_names_every_command_and_no_path(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: uavsearch [-h] {list,train,reproduce,evaluate,render,bench}")
    assert sys.executable not in out
    with pytest.raises(SystemExit):
        main(["trian"])
    hint = " ".join(capsys.readouterr().err.split())
    assert "train" in hint and "reproduce" in hint and sys.executable not in hint


def test_every_train_option_has_one_line_of_help(capsys):
    from uavsearch.algorithms.registry import TRAINERS
    from uavsearch.cli_train import train_args_class

    cls = train_args_class({name: c for name, (c, _) in TRAINERS.items()})
    for name, hint in typing.get_type_hints(cls, include_extras=True).items():
        helps = [m.help for m in typing.get_args(hint)[1:] if hasattr(m, "help")]
        assert helps and helps[0] and helps[0].strip() and not helps[0].startswith(" ("), name
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "(default: the scenario" not in out  # --evader shows its default once, as tyro writes it
    assert "--from" in out


@pytest.mark.parametrize("args,expected", [
    (["--lr-actor", "inf"], "lr_actor=inf must be a finite number"), (["--gamma", "nan"], "gamma=nan must be a finite number"),
    (["--scenario", "nowhere.yaml"], "map file='nowhere.yaml' does not exist"),
])  # fmt: skip
def test_a_bad_train_option_names_itself_and_writes_nothing(tmp_path, args, expected):
    run = tmp_path / "run"
    message = _fails(["train", *args, "--run-dir", str(run), "--no-progress"], tmp_path)
    assert expected in message and not run.exists()


def test_a_number_yaml_reads_as_text_is_still_a_number(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("reward: paper\nc2: 1e30\n")  # YAML 1.1 reads 1e30 (no dot) as a string
    assert make(str(path)).c2 == 1e30
    path.write_text("sensing_radius: far\n")
    assert "sensing_radius='far' must be a number" in _fails(["evaluate", "--scenario", str(path)], tmp_path)


def test_a_map_file_and_env_set_read_values_by_the_same_declarations(tmp_path):
    """One reader (`fieldcheck.coerce`) for both: the same changes as a map and as --env-set items give equal
    parameters, nested blocks and points included, and the same refusals."""
    from uavsearch.env.params import parse_overrides

    changes = {"starts": "[[100, 100], [500, 100]]", "random_obstacles": "{count: 3, side_max: 90}", "max_steps": "100",
               "evader": "random", "radar_sees_boundary": "false", "observed_teammates": "null", "c2": "1e30"}  # fmt: skip
    path = tmp_path / "m.yaml"
    path.write_text("".join(f"{k}: {v}\n" for k, v in changes.items()))
    from_map = make(str(path))
    from_cli = make("S0", **parse_overrides([f"{k}={v}" for k, v in changes.items()]))
    assert from_map == from_cli
    assert from_map.random_obstacles == RandomObstacles(count=3, side_max=90.0) and from_map.starts == ((100.0, 100.0), (500.0, 100.0))
    assert isinstance(from_map.max_steps, int) and from_map.c2 == 1e30
    for key, value, message in (("random_obstacles", "{colour: red}", "random_obstacles.colour='red' is an unknown key"),
                                ("starts", "[[1, 2, 3]]", "starts[0]=[1, 2, 3] must be a list of 2 numbers"),
                                ("max_steps", "abc", "max_steps='abc' must be an integer")):  # fmt: skip
        path.write_text(f"{key}: {value}\n")
        with pytest.raises(ValueError, match=message.replace("[", r"\[")):
            make(str(path))
        with pytest.raises(ValueError, match="env_set " + message.replace("[", r"\[")):
            parse_overrides([f"{key}={value}"])
