"""Checkpoints: a set (state.npz and meta.json) is replaced whole or not at all; damage is named, never hidden."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from uavsearch.algorithms.common import checkpoint


def _tree(x: float) -> dict:
    return {"a": np.full(3, x, np.float32), "b": np.arange(4, dtype=np.int32) + int(x)}


def test_a_saved_set_reads_back_and_a_new_one_replaces_it_whole(tmp_path):
    path = tmp_path / "last"
    checkpoint.save(path, _tree(1.0), {"r": np.ones(2)}, {"step": 1})
    checkpoint.save(path, _tree(2.0), {"r": np.zeros(2)}, {"step": 2})
    tree, extra, meta = checkpoint.load(path, _tree(0.0))
    assert meta == {"step": 2} and np.array_equal(tree["a"], _tree(2.0)["a"]) and np.array_equal(extra["r"], np.zeros(2))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["last"]  # no partial or old set left beside it


def test_a_swap_stopped_between_its_renames_leaves_the_previous_set(tmp_path):
    path = tmp_path / "last"
    checkpoint.save(path, _tree(1.0), meta={"step": 1})
    os.replace(path, tmp_path / ".last.old")  # the writer stopped after moving the old set aside
    assert checkpoint.present(path)
    tree, _, meta = checkpoint.load(path, _tree(0.0))
    assert meta == {"step": 1} and np.array_equal(tree["a"], _tree(1.0)["a"])
    checkpoint.save(path, _tree(3.0), meta={"step": 3})
    assert checkpoint.load(path, _tree(0.0))[2] == {"step": 3} and not (tmp_path / ".last.old").exists()


def test_a_cut_checkpoint_is_named_and_the_intact_ones_listed(tmp_path):
    run = tmp_path / "run"
    ckpts = run / "checkpoints"
    checkpoint.save(ckpts / "last", _tree(5.0), meta={"step": 50})
    checkpoint.save(ckpts / "best", _tree(3.0), meta={"step": 30, "success_rate": 0.5})
    for step in (10, 40):
        checkpoint.save(ckpts / "top" / f"step_{step}", _tree(1.0), meta={"step": step, "success_rate": 0.1})
    state = ckpts / "last" / "state.npz"
    state.write_bytes(state.read_bytes()[:100])
    with pytest.raises(checkpoint.DamagedCheckpoint, match=f"checkpoint file {str(state)!r} is damaged .*nothing was changed"):
        checkpoint.load(ckpts / "last", _tree(0.0))
    assert checkpoint.intact(run) == {"best": 30, "step_40": 40, "step_10": 10}  # newest top first
    note = checkpoint.intact_note(run, "train")
    assert "best (step 30), step_40 (step 40), step_10 (step 10)" in note and "--from best or --from step_40" in note
    (ckpts / "best" / "meta.json").write_text("{not json")
    assert "best" not in checkpoint.intact(run)
    assert json.loads((ckpts / "top" / "step_10" / "meta.json").read_text())["step"] == 10
