"""Several runs in one vmapped program (`runner.train_runs`) and trainers shared across the worlds of a spec.

MAPPO at the tiny size (helpers.TINY_BUDGET: 4000 steps, an evaluation every 2000): two runs that differ
in their world (the evader) and their seed train together.
"""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tests.helpers import leaves_equal, tiny_config
from uavsearch.algorithms.common.logger import read
from uavsearch.algorithms.common.rundir import RunDir
from uavsearch.algorithms.common.runner import group_size, last_group, load_state, train_run, train_runs
from uavsearch.algorithms.common.trainer import jit_many, jit_run
from uavsearch.algorithms.mappo.train import make_trainer

QUIET = {"progress": False, "tensorboard": False}
TINY = tiny_config("mappo")
WORLDS = (dataclasses.replace(TINY, evader="evasive"), dataclasses.replace(TINY, evader="random"))
SEEDS = (0, 1)


@pytest.fixture(scope="module")
def together(tmp_path_factory):
    """(root, trainers): both runs trained in one program, and the same split by a resume after one chunk."""
    root = tmp_path_factory.mktemp("runs")
    trainers = [make_trainer(c) for c in WORLDS]
    train_runs(trainers, [root / "a", root / "b"], SEEDS, **QUIET)
    split = [root / "split_a", root / "split_b"]
    train_runs(trainers, split, SEEDS, stop_after=TINY.eval_every, **QUIET)
    train_runs(trainers, split, SEEDS, **QUIET)
    return root, trainers


def test_trainers_of_one_spec_share_their_programs_and_keep_their_worlds():
    """Two evaders are two worlds of one spec: one run function, one lowered program, each state its own world."""
    a, b = (make_trainer(c) for c in WORLDS)
    assert a.run is b.run and a.update is b.update
    assert a.config.evader == "evasive" and b.config.evader == "random"  # what their run directories record
    sa, sb = (jax.eval_shape(t.init, jax.random.PRNGKey(0)) for t in (a, b))
    lowered = [jax.jit(a.run, static_argnums=1).lower(s, TINY.batch_steps).as_text() for s in (sa, sb)]
    assert lowered[0] == lowered[1]
    evasive = [bool(t.init(jax.random.PRNGKey(0)).world.world.evasive) for t in (a, b)]
    assert evasive == [True, False]


def test_a_run_of_a_group_starts_as_its_solo_run_and_records_what_a_solo_run_does(together):
    """Until the first update (one rollout of E envs x T steps) a member's rewards and losses equal its solo
    run's within float rounding (the vmapped program is another compilation, so later steps drift apart as
    any rounding change makes them); every run directory holds its own config, evaluations and checkpoints."""
    root, trainers = together
    n = TINY.eval_every
    states = [jax.tree.map(jnp.copy, t.init(jax.random.PRNGKey(s))) for t, s in zip(trainers, SEEDS)]
    _, grouped = jit_many(trainers[0])(jax.tree.map(lambda *x: jnp.stack(x), *states), n)
    for i, (trainer, seed, name) in enumerate(zip(trainers, SEEDS, "ab")):
        _, solo = jit_run(trainer)(jax.tree.map(jnp.copy, trainer.init(jax.random.PRNGKey(seed))), n)
        for k in ("train/reward", "losses/actor", "losses/value", "losses/entropy"):
            # metrics are per iteration ([iterations, T, E] or [iterations]): the first is index 0
            np.testing.assert_allclose(np.asarray(grouped[k][i][0]), np.asarray(solo[k][0]), rtol=1e-4, atol=1e-5,
                                       err_msg=k)  # fmt: skip
        assert not np.array_equal(np.asarray(grouped["train/reward"][i]), np.asarray(grouped["train/reward"][1 - i]))
        records = read(root / name)
        assert [r["step"] for r in records] == [2000, 4000] and all("eval/success_rate" in r for r in records)
        assert json.loads((root / name / "config.json").read_text())["evader"] == trainer.config.evader
        meta = RunDir(root / name).last_meta()
        assert meta["finished"] and meta["history"] == [{"step": 0, "event": "trained with 2 runs in one vmapped program"}]
        assert RunDir(root / name).best.exists()


def test_a_resumed_group_ends_where_the_straight_one_does(together):
    root, trainers = together
    for trainer, seed, name in zip(trainers, SEEDS, "ab"):
        straight, split = load_state(root / name, trainer, seed)[0], load_state(root / f"split_{name}", trainer, seed)[0]
        assert leaves_equal(straight, split)
        assert read(root / name) == [{**r, "train/steps_per_s": q["train/steps_per_s"]}
                                     for r, q in zip(read(root / f"split_{name}"), read(root / name))]  # fmt: skip


def test_a_run_of_a_group_resumed_alone_says_so_once(tmp_path):
    trainers = [make_trainer(c) for c in WORLDS]
    dirs = [tmp_path / "a", tmp_path / "b"]
    train_runs(trainers, dirs, SEEDS, stop_after=TINY.eval_every, **QUIET)
    train_run(trainers[0], dirs[0], SEEDS[0], **QUIET)
    longer = make_trainer(dataclasses.replace(WORLDS[0], steps=TINY.steps + TINY.eval_every))
    train_run(longer, dirs[0], SEEDS[0], **QUIET)  # alone again: nothing more to say of its program
    meta = RunDir(dirs[0]).last_meta()
    assert meta["finished"] and meta["step"] == TINY.steps + TINY.eval_every
    assert meta["history"] == [{"step": 0, "event": "trained with 2 runs in one vmapped program"},
                               {"step": TINY.eval_every, "event": "trained alone"},
                               {"step": TINY.steps, "event": f"extended to {TINY.steps + TINY.eval_every} steps"}]
    assert group_size(meta["history"]) == 2 and last_group(meta["history"]) == 1
    assert last_group(meta["history"][:1]) == 2 and last_group([]) == 1


def test_runs_that_cannot_share_a_program_are_refused_before_anything_is_written(tmp_path):
    other = make_trainer(dataclasses.replace(TINY, hidden=32))
    with pytest.raises(ValueError, match="do not share one program"):
        train_runs([make_trainer(TINY), other], [tmp_path / "x", tmp_path / "y"], [0, 0], **QUIET)
    with pytest.raises(ValueError, match="given twice"):
        train_runs([make_trainer(TINY)] * 2, [tmp_path / "x"] * 2, [0, 1], **QUIET)
    assert not any(tmp_path.iterdir())


def test_train_missing_trains_what_is_missing_together(together, tmp_path):
    """`runner.train_missing` skips finished runs and trains the rest that share a program in one group:
    here the same two worlds and seeds as `together`, so the same program gives the same records."""
    from uavsearch.algorithms.common.runner import train_missing

    root, (a, b) = together
    runs = [(a, 0, root / "a"), (a, 0, tmp_path / "a"), (b, 1, tmp_path / "b")]
    assert train_missing(runs, **QUIET) == [[tmp_path / "a", tmp_path / "b"]]
    for name in "ab":
        steps_free = [[{k: v for k, v in r.items() if k != "train/steps_per_s"} for r in read(d / name)]
                      for d in (root, tmp_path)]  # fmt: skip
        assert steps_free[0] == steps_free[1]
    assert train_missing(runs, **QUIET) == []  # all finished: nothing trains


def test_the_runs_name_the_commit_they_started_at_not_one_read_after_a_start(tmp_path, monkeypatch):
    """A start (with imitation, minutes of DAgger) may see the checkout edited meanwhile: every run of the
    group names the commit read before the first start, the code that was imported and runs."""
    from uavsearch.algorithms.common import runner

    now = ["abc1234"]
    monkeypatch.setattr(runner, "git_commit", lambda: now[0])

    def edited_during(trainer):
        def init(key, *args):
            now[0] = "abc1234+dirty"  # a tracked file changed while this run started
            return trainer.init(key, *args)

        return trainer._replace(init=init)

    trainers = [edited_during(make_trainer(c)) for c in WORLDS]
    dirs = [tmp_path / "a", tmp_path / "b"]
    train_runs(trainers, dirs, SEEDS, stop_after=TINY.eval_every, **QUIET)
    assert [RunDir(d).last_meta()["commits"] for d in dirs] == [["abc1234"], ["abc1234"]]
    train_runs(trainers, dirs, SEEDS, **QUIET)  # resumed at the edited checkout: a second entry
    assert [RunDir(d).last_meta()["commits"] for d in dirs] == [["abc1234", "abc1234+dirty"]] * 2
