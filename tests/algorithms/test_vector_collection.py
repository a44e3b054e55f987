"""The off-policy loop with several environments and several updates per collection step (NGASAC, whose
critic reads the graph inputs): step counts, what the replay holds and in which order, when updates start
and how many there are, the evaluation schedule, exact resume, and the config's checks.

One environment and one update per step (the default) is the program the contract tests and the recorded
digests check (tests/algorithms/test_contract.py).
"""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from tests.helpers import leaves_equal, tiny_config
from uavsearch.algorithms.common import checkpoint
from uavsearch.algorithms.common.checkpoint import saved_tree
from uavsearch.algorithms.common.logger import read
from uavsearch.algorithms.common.runner import train_run
from uavsearch.algorithms.sac.train import make_trainer
from uavsearch.env.make import make

E, U = 4, 2  # environments per collection step, updates per collection step
# the contract's tiny NGASAC (batch 16) on 5-step episodes: 40 transitions are 10 collection steps
CFG = dataclasses.replace(tiny_config("ngasac"), steps=40, eval_every=20, eval_episodes=2, num_envs=E,
                          updates_per_step=U)  # fmt: skip
PARAMS = make("S0", "evasive", max_steps=5)
QUIET = {"progress": False, "tensorboard": False}


@pytest.fixture(scope="module")
def collected():
    """(trainer, state, metrics) of the whole 40-step run in one call."""
    trainer = make_trainer(CFG, PARAMS)
    state, m = jax.jit(trainer.run, static_argnums=1)(trainer.init(jax.random.PRNGKey(0)), CFG.steps)
    return trainer, state, jax.tree.map(np.asarray, m)


def test_steps_count_transitions_and_updates_start_with_the_first_batch(collected):
    _, state, m = collected
    assert int(state.step) == 40 and int(state.replay.current_index) == 40
    assert m["train/reward"].shape == (10, E) and m["updated"].shape == (10, U)
    # 16 transitions are stored after the 4th collection step (4 x 4): from then on, two updates each
    updated = m["updated"]
    assert not updated[:3].any() and updated[3:].all()
    assert updated.sum() == CFG.gradient_updates == (10 - 4 + 1) * U
    counts = [int(c) for _, c in optax.tree_utils.tree_get_all_with_path(state.learner.opt_critic, "count")]
    assert counts and all(c == CFG.gradient_updates for c in counts)  # Adam's and the schedule's steps
    q = m["losses/q"]
    assert np.all(q[:3] == 0) and np.all(q[3:] > 0)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves(state.learner))


def test_replay_holds_each_environment_in_order(collected):
    """Item 4k + e is environment e's transition at collection step k: its next observation is the one
    that environment's next transition starts from, except where its episode ended (the true last one)."""
    _, state, m = collected
    exp = jax.tree.map(lambda x: np.asarray(x[0, :40]).reshape(10, E, *x.shape[2:]), state.replay.experience)
    done = m["train/done"]
    assert done[:9].any() and not done[:9].all()  # 5-step episodes: both kinds of transition are checked
    assert not np.array_equal(exp.obs[2, 0], exp.obs[2, 1])  # the environments are not copies of one another
    for k in range(9):
        for e in range(E):
            if done[k, e]:
                assert not np.allclose(exp.next_obs[k, e], exp.obs[k + 1, e])
            else:
                np.testing.assert_array_equal(exp.next_obs[k, e], exp.obs[k + 1, e])
    np.testing.assert_array_equal(exp.reward, m["train/reward"])
    # the graph inputs travel with their environment too
    for k in range(9):
        for e in np.flatnonzero(~done[k]):
            assert all(np.array_equal(now[k + 1, e], then[k, e])
                       for now, then in zip(jax.tree.leaves(exp.graph), jax.tree.leaves(exp.next_graph)))  # fmt: skip


def test_evaluations_fall_on_their_schedule_and_a_resume_continues_exactly(tmp_path):
    trainer = make_trainer(CFG)
    train_run(trainer, tmp_path / "straight", 0, **QUIET)
    train_run(trainer, tmp_path / "split", 0, stop_after=20, **QUIET)
    train_run(trainer, tmp_path / "split", 0, **QUIET)
    rows = read(tmp_path / "straight")
    assert [r["step"] for r in rows] == [20, 40] and all("eval/success_rate" in r for r in rows)
    template = saved_tree(jax.eval_shape(trainer.init, jax.random.PRNGKey(0)))
    a, extra_a, _ = checkpoint.load(tmp_path / "straight" / "checkpoints" / "last", template)
    b, extra_b, meta = checkpoint.load(tmp_path / "split" / "checkpoints" / "last", template)
    assert leaves_equal(a, b) and meta["finished"] and int(a.step) == 40
    assert all(np.array_equal(extra_a[k], extra_b[k]) for k in extra_a)
    strip = lambda rs: [{k: v for k, v in r.items() if k != "train/steps_per_s"} for r in rs]  # noqa: E731
    assert strip(rows) == strip(read(tmp_path / "split"))
    saved = json.loads((tmp_path / "straight" / "config.json").read_text())
    assert saved["num_envs"] == E and saved["updates_per_step"] == U


@pytest.mark.parametrize(
    ("fields", "message"),
    [({"num_envs": 0}, "num_envs=0 must be > 0"), ({"updates_per_step": -1}, "updates_per_step=-1 must be > 0"),
     ({"num_envs": 3}, "steps=40 must be a multiple of num_envs=3"),
     ({"num_envs": 8, "eval_every": 12}, "eval_every=12 must be a multiple of num_envs=8"),
     ({"num_envs": 40, "buffer_size": 32}, "num_envs=40 must not exceed buffer_size=32")],
)  # fmt: skip
def test_bad_collection_settings_name_the_field(fields, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(CFG, **fields).validate()


def test_gradient_updates_count_every_collection_step_from_the_first_full_batch():
    one = dataclasses.replace(CFG, num_envs=1, updates_per_step=1, steps=40)
    assert one.gradient_updates == 40 - 16 + 1  # one environment: each step from the 16th on
    odd = dataclasses.replace(CFG, num_envs=5, updates_per_step=3, steps=40)
    assert odd.gradient_updates == (8 - 4 + 1) * 3  # 20 transitions after the 4th step hold the first 16
