"""RunDir names a run directory's parts and PolicySpec reads a policy's name, each in one place."""

import pathlib

import pytest

from uavsearch.algorithms.common.rundir import PolicySpec, RunDir


def test_a_policy_spec_reads_every_form():
    assert PolicySpec.parse("heuristic") == PolicySpec("scripted", "heuristic")
    assert PolicySpec.parse("pretrained:ngasac-evasive") == PolicySpec("pretrained", "ngasac-evasive")
    assert PolicySpec.parse("runs/x") == PolicySpec("run", "runs/x", "best")
    assert PolicySpec.parse("runs/x:step_4000").checkpoint == "step_4000"
    assert PolicySpec.parse("runs/x:last").run == RunDir(pathlib.Path("runs/x"))
    for bad in ("runs/x:step_", "runs/x:step_4k", "runs/x:first"):
        with pytest.raises(ValueError, match=rf"checkpoint='{bad.split(':')[1]}' in '{bad}' is unknown; valid: best, last, start, step_N"):
            PolicySpec.parse(bad)


def test_a_run_directory_names_its_checkpoints_and_orders_its_tops_by_step(tmp_path):
    run = RunDir(tmp_path)
    assert run.checkpoint("last") == tmp_path / "checkpoints" / "last" and run.config == tmp_path / "config.json"
    assert run.checkpoint("step_30") == tmp_path / "checkpoints" / "top" / "step_30"
    for step in (300, 20, 1000):
        run.top(step).mkdir(parents=True)
    (run.top_dir / "step_x").mkdir()  # not a top checkpoint
    assert [d.name for d in run.tops()] == ["step_20", "step_300", "step_1000"]  # by number, not by name
    assert not run.finished
    run.last.mkdir(parents=True)
    (run.last / "meta.json").write_text('{"step": 5, "finished": true}')
    assert run.finished and run.last_meta()["step"] == 5
