"""Map files: a valid file loads; each kind of bad file fails naming the key and the value."""

import json

import pytest

from uavsearch.env import make
from uavsearch.env.maps import load_map

GOOD = """
base: S0
starts: [[80, 80], [80, 100], [100, 80]]
obstacles:
  - [215, 215, 285, 285]
  - [400, 400, 470, 480]
evader: random
max_steps: 100
"""


def _write(tmp_path, text, name="map.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_valid_yaml_and_json(tmp_path):
    p = load_map(_write(tmp_path, GOOD))
    assert p.obstacles == ((215.0, 215.0, 285.0, 285.0), (400.0, 400.0, 470.0, 480.0))
    assert p.evader == "random" and p.max_steps == 100 and p.n_agents == 3
    j = _write(tmp_path, json.dumps({"obstacles": [[0, 0, 50, 50]], "starts": [[100, 100]]}), "m.json")
    q = make(j, "evasive")
    assert q.n_agents == 1 and q.evader == "evasive" and q.n_obstacles == 1
    r = load_map(_write(tmp_path, "observed_teammates: 1", "t.yaml"))
    assert r.observed_teammates == 1 and isinstance(r.observed_teammates, int)


@pytest.mark.parametrize(
    "text,pattern",
    [
        ("obstacles: [[300, 300, 400, 400], [350, 350, 450, 450]]", r"obstacles\[1\]=\(350.0, 350.0, 450.0, 450.0\) overlaps obstacles\[0\]"),
        ("obstacles: [[950, 950, 1050, 1020]]", r"obstacles\[0\]=\(950.0, 950.0, 1050.0, 1020.0\) lies outside the area"),
        ("obstacles: [[60, 60, 120, 120]]", r"starts\[0\]=\(80.0, 80.0\) lies inside obstacles\[0\]"),
        ("speed_limit: 3", r"speed_limit=3 is an unknown key"),
        ("max_steps: abc", r"max_steps='abc' must be an integer"),
        ("sensing_radius: [1, 2]", r"sensing_radius=\[1, 2\] must be a number"),
        ("evader: sneaky", r"evader='sneaky' must be one of"),
        ("obstacles: 5", r"obstacles=5 must be a list"),
        ("obstacles: [[1, 2, 3]]", r"obstacles\[0\]=\[1, 2, 3\] must be a list of 4 numbers"),
        ("random_obstacles: {count: 3, colour: red}", r"random_obstacles.colour='red' is an unknown key"),
        ("base: S9", r"base='S9' is unknown"),
        ("radar_sees_boundary: 1", r"radar_sees_boundary=1 must be true or false"),
        ("observed_teammates: 1.5", r"observed_teammates=1.5 must be an integer"),
        ("- just a list", r"must be a mapping"),
    ],
)
def test_bad_maps_name_key_and_value(tmp_path, text, pattern):
    with pytest.raises(ValueError, match=pattern):
        load_map(_write(tmp_path, text))


def test_unknown_scenario_and_missing_file(tmp_path):
    with pytest.raises(ValueError, match=r"scenario='S7' is unknown"):
        make("S7")
    with pytest.raises(ValueError, match=r"evader='fast' is unknown"):
        make("S0", "fast")
    with pytest.raises(ValueError, match=r"does not exist"):
        make(str(tmp_path / "none.yaml"))


@pytest.mark.parametrize(
    "name,text,pattern",
    [
        ("bad.yaml", "starts: [[80, 80]\nevader: random\n", r"bad.yaml'?: line 2, column 1: expected ',' or ']'"),
        ("tab.yaml", "a: 1\n\tb: 2\n", r"tab.yaml'?: line 2, column 1: found character '\\t'"),
        ("bad.json", '{"starts": [[80, 80]],}', r"bad.json'?: line 1, column 23: Expecting property name"),
    ],
)
def test_a_malformed_file_gives_one_line_with_file_line_column_and_reason(tmp_path, name, text, pattern):
    with pytest.raises(ValueError, match=pattern) as e:
        make(_write(tmp_path, text, name))
    assert "\n" not in str(e.value)


def test_a_map_files_evader_wins_unless_one_is_passed(tmp_path):
    path = _write(tmp_path, GOOD)  # evader: random
    assert make(path).evader == "random"
    assert make(path, "evasive").evader == "evasive"
    assert make("S0").evader == "evasive"  # the presets' own
