"""The trainer contract over every registered algorithm, at the tiny size of tests/helpers.py.

Same seed -> same state (in another process: the recorded digests,
tests/bitwise.py; after a resume: bitwise where an uninterrupted run ends), another seed ->
another state, the run loop compiles once, and `jax.vmap` over seeds gives each seed's run. A new
algorithm is covered by registering it (and, if needed, giving it a tiny budget in helpers.py).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax._src import monitoring

from tests import bitwise
from tests.helpers import leaves_equal, tiny_trainer
from uavsearch.algorithms.common import checkpoint
from uavsearch.algorithms.common.checkpoint import saved_tree
from uavsearch.algorithms.common.logger import read
from uavsearch.algorithms.common.runner import load_state, train_run
from uavsearch.algorithms.common.trainer import jit_run, pure_train
from uavsearch.algorithms.registry import ALGORITHMS

QUIET = {"progress": False, "tensorboard": False}


@pytest.fixture(scope="module", params=ALGORITHMS)
def runs(request, tmp_path_factory):
    """(algo, trainer, root, compilations of the run loop): tiny runs of one algorithm.

    straight (seed 0), split (seed 0, stopped after one chunk, then resumed), other (seed 1, one chunk).
    """
    algo = request.param
    trainer = tiny_trainer(algo)
    root = tmp_path_factory.mktemp(algo)
    name = f"jit({trainer.run.__name__})"
    compiled = []

    def listen(event, duration, fun_name=None, **kwargs):
        if event == "/jax/core/compile/backend_compile_duration" and fun_name == name:
            compiled.append(fun_name)

    monitoring.register_event_duration_secs_listener(listen)
    try:
        train_run(trainer, root / "straight", 0, **QUIET)
        train_run(trainer, root / "split", 0, stop_after=trainer.config.eval_every, **QUIET)
        train_run(trainer, root / "split", 0, **QUIET)
        train_run(trainer, root / "other", 1, stop_after=trainer.config.eval_every, **QUIET)
    finally:
        monitoring.unregister_event_duration_listener(listen)
    return algo, trainer, root, compiled


def _last(trainer, run_dir, seed=0):
    """The final state of a run directory (replay restored)."""
    return load_state(run_dir, trainer, seed)[0]


def test_same_seed_same_state_other_seed_another(runs):
    """The same seed gives the same state in another process (the recorded digests, see below) and
    after a resume (the split run); another seed gives another state."""
    _, trainer, root, _ = runs
    straight, other = _last(trainer, root / "straight", 0), _last(trainer, root / "other", 1)
    fresh = jax.tree.map(jnp.copy, trainer.init(jax.random.PRNGKey(0)))  # one buffer per leaf, as the run loop does
    first_chunk = jit_run(trainer, donate=True)(fresh, trainer.config.eval_every)[0]
    assert not leaves_equal(trainer.weights(first_chunk).actor, trainer.weights(other).actor)
    init = trainer.init(jax.random.PRNGKey(0))
    assert not leaves_equal(trainer.weights(init).actor, trainer.weights(straight).actor)  # updates happened
    floats = [x for x in jax.tree.leaves(straight) if jnp.issubdtype(x.dtype, jnp.floating)]
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in floats)
    assert int(straight.step) == trainer.config.steps


def test_the_run_loop_compiles_once(runs):
    _, _, _, compiled = runs
    assert len(compiled) == 1, compiled  # three runs, a resume among them, one compilation


def test_resume_continues_exactly(runs):
    _, trainer, root, _ = runs
    template = saved_tree(jax.eval_shape(trainer.init, jax.random.PRNGKey(0)))
    a, extra_a, _ = checkpoint.load(root / "straight" / "checkpoints" / "last", template)
    b, extra_b, meta_b = checkpoint.load(root / "split" / "checkpoints" / "last", template)
    assert leaves_equal(a, b) and extra_a.keys() == extra_b.keys() and meta_b["finished"]
    assert all(np.array_equal(extra_a[k], extra_b[k]) for k in extra_a)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "train/steps_per_s"} for r in rows]  # noqa: E731
    assert strip(read(root / "straight")) == strip(read(root / "split"))


def test_final_state_is_bitwise_the_recorded_one(runs):
    algo, trainer, root, _ = runs
    now = bitwise.training_digests(trainer, root / "straight", read(root / "straight"))
    assert now == {k: bitwise.expect(f"train/{algo}/{k}") for k in now}


@pytest.mark.slow
def test_vmap_over_seeds_gives_each_seeds_run(runs):
    """One chunk of two seeds under jax.vmap equals the solo runs up to float rounding (vmapped
    reductions add in another order), while the two seeds differ by far more."""
    _, trainer, root, _ = runs
    n, keys = trainer.config.eval_every, jnp.stack([jax.random.PRNGKey(0), jax.random.PRNGKey(1)])
    both, _ = jax.jit(jax.vmap(pure_train(trainer, n)))(keys)
    seed0 = jit_run(trainer, donate=True)(jax.tree.map(jnp.copy, trainer.init(keys[0])), n)[0]
    solos = [trainer.weights(seed0).actor, trainer.weights(_last(trainer, root / "other", 1)).actor]
    for i, solo in enumerate(solos):
        for x, y in zip(jax.tree.leaves(solo), jax.tree.leaves(trainer.weights(both).actor)):
            np.testing.assert_allclose(np.asarray(y[i]), np.asarray(x), rtol=5e-2, atol=5e-3)
    gap = max(float(jnp.max(jnp.abs(a - b))) for a, b in zip(jax.tree.leaves(solos[0]), jax.tree.leaves(solos[1])))
    assert gap > 0.1


def test_top_candidates_are_kept_and_the_choice_reevaluates_them(runs):
    """Every evaluation's weights are kept while there are fewer than TOP_K (the tiny runs evaluate twice),
    bitwise the same after a resume, and the selection scores each on fresh episodes."""
    from uavsearch.episodes import select_checkpoint

    algo, trainer, root, _ = runs
    steps = sorted(int(d.name[5:]) for d in (root / "straight" / "checkpoints" / "top").iterdir())
    assert steps == [trainer.config.eval_every, trainer.config.steps]
    for step in steps:
        a, b = (np.load(root / r / "checkpoints" / "top" / f"step_{step}" / "state.npz") for r in ("straight", "split"))
        assert all(np.array_equal(a[k], b[k]) for k in a.files)
    chosen = select_checkpoint(root / "straight", "S0", None, episodes=4)
    assert set(chosen["candidates"]) == set(steps) and chosen["chosen"].endswith(f":step_{chosen['step']}")
    assert all(0.0 <= c["selection"] <= 1.0 for c in chosen["candidates"].values())
