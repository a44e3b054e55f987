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


def test_a_report_directory_reads_as_a_run_whose_best_is_the_checkpoint_it_chose(tmp_path):
    report = RunDir(tmp_path)
    report.reported.mkdir()
    assert report.checkpoint("best") == tmp_path / "checkpoint"  # no checkpoints/: a report directory
    assert report.checkpoint("last") == tmp_path / "checkpoints" / "last"  # a report keeps no other checkpoint
    report.best.mkdir(parents=True)
    assert report.checkpoint("best") == tmp_path / "checkpoints" / "best"  # a run directory's own best comes first


def test_a_committed_report_evaluates_with_the_weights_of_the_policy_shipped_from_it():
    import jax
    import numpy as np

    from uavsearch.algorithms.registry import load_run

    root = pathlib.Path(__file__).resolve().parents[2]
    def same(a, b) -> bool:
        leaves = jax.tree.leaves(jax.tree.map(lambda x, y: np.array_equal(np.asarray(x), np.asarray(y)), a, b))
        return bool(leaves) and all(leaves)

    reports = root / "results" / "mappo_entity_family_2e6"
    _, shipped = load_run("pretrained:mappo-family")  # shipped from seed 2's report's checkpoint
    assert same(load_run(str(reports / "report_s2"))[1], shipped)
    assert not same(load_run(str(reports / "report_s0"))[1], shipped)  # another seed's chosen checkpoint
