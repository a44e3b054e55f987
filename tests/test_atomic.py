"""Files written whole (`uavsearch.atomic`): a reader sees the old file or the new one, never a part."""

import json

import pytest

from uavsearch.atomic import atomic_path, write_atomic


def test_write_atomic_leaves_the_new_text_and_nothing_else(tmp_path):
    path = tmp_path / "plan.json"
    write_atomic(path, "old\n")
    write_atomic(path, json.dumps({"a": 1}))
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_while_writing_a_reader_and_the_final_glob_see_only_the_old_file(tmp_path):
    path = tmp_path / "ngasac_s0.json"
    path.write_text('{"old": true}')
    with atomic_path(path) as tmp:
        tmp.write_text('{"new": tr')  # half written
        assert json.loads(path.read_text()) == {"old": True}
        assert list(tmp_path.glob("*.json")) == [path]  # the raw records' glob never reads the temporary file
        tmp.write_text('{"new": true}')
    assert json.loads(path.read_text()) == {"new": True}
    assert [p.name for p in tmp_path.iterdir()] == ["ngasac_s0.json"]


def test_a_failed_write_keeps_the_old_file_and_removes_its_temporary(tmp_path):
    path = tmp_path / "fig13.png"
    path.write_bytes(b"old figure")
    with pytest.raises(RuntimeError, match="drawing failed"):
        with atomic_path(path) as tmp:
            tmp.write_bytes(b"half a fig")
            raise RuntimeError("drawing failed")
    assert path.read_bytes() == b"old figure"
    assert [p.name for p in tmp_path.iterdir()] == ["fig13.png"]


def test_a_new_file_appears_only_when_written_whole(tmp_path):
    path = tmp_path / "episode_evasive.gif"
    with atomic_path(path) as tmp:
        tmp.write_bytes(b"GIF89a")
        assert not path.exists()
    assert path.read_bytes() == b"GIF89a"
