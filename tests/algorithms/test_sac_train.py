"""The SAC trainer: when updates start, what replay stores, run-dir guards, config errors, compiler options.

The contract every trainer shares (seeds, vmap, one compilation, exact resume) is tests/algorithms/test_contract.py.
"""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.algorithms.common.runner import RunDirError, train_run
from uavsearch.algorithms.common.team import normalises_actor_inputs
from uavsearch.algorithms.common.trainer import jit_run, library_dots_only
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.sac.networks import make_networks
from uavsearch.algorithms.sac.train import make_trainer
from uavsearch.env.make import make
from tests.helpers import leaves_equal, tiny_config

TINY = tiny_config("ngasac")  # the contract's tiny NGASAC: equal configs share one trainer and its compilations
CHUNK = TINY.eval_every  # the run loop's chunk: the same static length compiles once


def _chunk(key):
    """(state, per-step metrics) of the first chunk of steps from a seed, through the run loop's jitted scan."""
    trainer = make_trainer(TINY)
    return jit_run(trainer, donate=True)(jax.tree.map(jnp.copy, trainer.init(key)), CHUNK)  # one buffer per leaf


def test_same_seed_same_parameters_and_updates_start_after_one_batch():
    s1, m1 = _chunk(jax.random.PRNGKey(0))
    s2, _ = _chunk(jax.random.PRNGKey(0))
    assert leaves_equal(s1.learner, s2.learner)
    s3, _ = _chunk(jax.random.PRNGKey(1))
    assert not leaves_equal(s1.learner.actor, s3.learner.actor)
    init = make_trainer(TINY).init(jax.random.PRNGKey(0))
    assert not leaves_equal(init.learner.critic, s1.learner.critic) and not leaves_equal(
        init.learner.critic, s1.learner.target
    )
    # updates start once one batch is stored: step 16 of the chunk
    q = np.asarray(m1["losses/q"])
    assert np.all(q[: TINY.batch_size - 1] == 0) and np.all(q[TINY.batch_size :] > 0)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves((s1.learner, m1)))


def test_replay_stores_terminated_not_truncated_and_the_true_final_obs():
    params = make("S0", "evasive", max_steps=5)
    cfg = SACConfig(steps=12, buffer_size=64, batch_size=32, hidden=8, gat_features=2)
    trainer = make_trainer(cfg, params)
    state, m = jax.jit(trainer.run, static_argnums=1)(trainer.init(jax.random.PRNGKey(0)), 12)
    exp = jax.tree.map(lambda x: np.asarray(x[0, :12]), state.replay.experience)
    done = np.asarray(m["train/done"])
    assert done[4] and done[9] and not np.asarray(m["train/collision_departure"]).any()
    assert not exp.terminated.any()  # timeouts are truncations: they bootstrap
    for t in range(11):
        if done[t]:  # the stored next obs is the episode's last, not the reset's first
            assert not np.allclose(exp.next_obs[t], exp.obs[t + 1])
        else:
            np.testing.assert_array_equal(exp.next_obs[t], exp.obs[t + 1])


def test_run_dir_guards(tmp_path):
    trainer = make_trainer(TINY)
    run = tmp_path / "run"
    train_run(trainer, run, seed=0, progress=False, tensorboard=False)
    before = {p: p.stat().st_mtime_ns for p in run.rglob("*")}
    with pytest.raises(RunDirError, match="finished"):
        train_run(trainer, run, seed=0, progress=False, tensorboard=False)
    with pytest.raises(RunDirError, match="another config.*seed: 0 there, 1 here"):
        train_run(trainer, run, seed=1, progress=False, tensorboard=False)
    assert before == {p: p.stat().st_mtime_ns for p in run.rglob("*")}
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("x")
    with pytest.raises(RunDirError, match="not empty"):
        train_run(trainer, tmp_path / "other", seed=0, progress=False, tensorboard=False)


@pytest.mark.parametrize("field,value", [("steps", -1), ("batch_size", 0), ("tau", 1.5), ("algo", "sac")])
def test_bad_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=f"{field}={value!r}"):
        SACConfig(**{field: value}).validate()


def test_validate_names_every_bad_field_with_its_value():
    with pytest.raises(ValueError) as e:
        SACConfig(steps=-1, tau=1.5, flows=-2, batch_size=600, buffer_size=500, env_set=("c2",)).validate()
    message = str(e.value)
    for part in ("steps=-1 must be > 0", "tau=1.5 must lie in [0, 1]", "flows=-2 must be >= 0",
                 "batch_size=600 must not exceed buffer_size=500", "env_set item 'c2' must look like KEY=VALUE"):
        assert part in message, (part, message)
    assert SACConfig().validate() == SACConfig()


def test_a_config_field_added_later_resumes_at_its_default(tmp_path):
    trainer = make_trainer(TINY)
    run = tmp_path / "run"
    train_run(trainer, run, seed=0, progress=False, tensorboard=False, stop_after=CHUNK)
    saved = json.loads((run / "config.json").read_text())
    del saved["lr_decay"]  # as written before the field existed
    (run / "config.json").write_text(json.dumps(saved))
    assert train_run(trainer, run, seed=0, progress=False, tensorboard=False)["finished"]
    other = make_trainer(SACConfig(**{**TINY.__dict__, "env_set": ("approach_reward=difference",)}))
    assert other.env_params.approach_reward == "difference"
    with pytest.raises(RunDirError, match="env_set"):
        train_run(other, run, seed=0, progress=False, tensorboard=False)


def test_env_set_errors_name_the_item():
    with pytest.raises(ValueError, match="'nokey' is not an EnvParams field"):
        make_trainer(SACConfig(env_set=("nokey=3",)))
    with pytest.raises(ValueError, match="must look like KEY=VALUE"):
        SACConfig(env_set=("approach_reward",)).validate()


def test_the_trainers_compiler_options_change_only_rounding():
    """NGASAC's update jitted with its XLA options equals the update with XLA's defaults to 1e-5."""
    trainer = make_trainer(TINY)
    assert trainer.compiler_options == (library_dots_only() if jax.default_backend() == "cpu" else {})
    state, _ = _chunk(jax.random.PRNGKey(0))
    key = jax.random.PRNGKey(3)
    ours = jax.jit(trainer.update, compiler_options=trainer.compiler_options or None)(state, key)
    default = jax.jit(trainer.update)(state, key)
    for a, b in zip(jax.tree.leaves(ours), jax.tree.leaves(default)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-5)


def test_env_set_values_are_read_as_the_fields_types():
    from uavsearch.algorithms.common.config import parse_env_set

    got = parse_env_set(("c2=1e30", "obs_time=true", "max_steps=70", "reward=paper", "observed_teammates=none"))
    assert got == {"c2": 1e30, "obs_time": True, "max_steps": 70, "reward": "paper", "observed_teammates": None}
    assert isinstance(got["c2"], float) and isinstance(got["max_steps"], int)
    for item, message in (("c2=lots", "c2='lots' must be a number"), ("reward=papr", "must be one of 'paper', 'aligned'"),
                          ("obs_time=maybe", "must be true or false"), ("max_steps=1.5", "must be an integer")):
        with pytest.raises(ValueError, match=message):
            SACConfig(env_set=(item,)).validate()


def test_keep_top_keeps_the_k_best_and_earlier_on_ties(tmp_path):
    from uavsearch.algorithms.common.runner import keep_top

    weights = {"w": np.zeros(2)}
    for step, success in ((10, 0.2), (20, 0.5), (30, 0.5), (40, 0.1), (50, 0.6), (60, 0.5)):
        keep_top(tmp_path, weights, step, success, k=3)
    kept = sorted(int(d.name[5:]) for d in (tmp_path / "checkpoints" / "top").iterdir())
    assert kept == [20, 30, 50]  # 0.6, then the two earliest 0.5s; 60's 0.5 ties the third and loses


def test_a_config_saved_before_the_aligned_defaults_reads_as_trained():
    from uavsearch.algorithms.common.compat import read_saved

    old = {"algo": "mappo", "env_set": ["area_unit=m2"], "seed": 0}
    legacy = ["reward=paper", "obs_time=false", "obs_detection=false", "obs_since_loss=false", "accel_action=symmetric"]
    assert read_saved(old) == {"algo": "mappo", "env_set": [*legacy, "area_unit=m2"], "seed": 0,
                               "config_generation": 1, "value_norm": False}  # fmt: skip
    named = read_saved({"algo": "ngasac", "env_set": ["reward=aligned"]})["env_set"]
    assert named == [*legacy[1:], "reward=aligned"]  # what a config names stays
    new = {"algo": "mappo", "env_set": [], "config_generation": 2}
    assert read_saved(new) is new


def test_a_finished_run_extends_to_the_run_trained_straight(tmp_path):
    """--steps larger than a finished run's goes on from its last checkpoint, to the state, replay and records of a
    run trained straight to the larger count (without lr_decay, whose schedule spans the run's steps)."""
    from uavsearch.algorithms.common.checkpoint import load, saved_tree
    from uavsearch.algorithms.common.logger import read
    from uavsearch.algorithms.common.runner import FinishedRunError

    fields = {**TINY.__dict__, "lr_decay": False}
    short, long = make_trainer(SACConfig(**fields)), make_trainer(SACConfig(**{**fields, "steps": TINY.steps + CHUNK}))
    quiet = {"progress": False, "tensorboard": False}
    train_run(short, tmp_path / "extended", 0, **quiet)
    with pytest.raises(FinishedRunError):
        train_run(short, tmp_path / "extended", 0, **quiet)
    meta = train_run(long, tmp_path / "extended", 0, **quiet)
    assert meta["finished"] and meta["history"] == [{"step": TINY.steps, "event": f"extended to {TINY.steps + CHUNK} steps"}]
    train_run(long, tmp_path / "straight", 0, **quiet)
    template = saved_tree(jax.eval_shape(long.init, jax.random.PRNGKey(0)))
    a, extra_a, _ = load(tmp_path / "extended" / "checkpoints" / "last", template)
    b, extra_b, _ = load(tmp_path / "straight" / "checkpoints" / "last", template)
    assert leaves_equal(a, b) and all(np.array_equal(extra_a[k], extra_b[k]) for k in extra_b)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "train/steps_per_s"} for r in rows]  # noqa: E731
    assert strip(read(tmp_path / "extended")) == strip(read(tmp_path / "straight"))
    assert json.loads((tmp_path / "extended" / "config.json").read_text())["steps"] == TINY.steps + CHUNK
    with pytest.raises(RunDirError, match="would shorten it"):
        train_run(short, tmp_path / "extended", 0, **quiet)


def _anchored(weight: float):
    return make_trainer(SACConfig(**{**TINY.__dict__, "anchor_weight": weight}))


def test_the_anchor_is_a_copy_of_the_start_actors_and_absent_at_weight_zero():
    """Traced only: the default learner has no anchor leaves (its checkpoints are unchanged); an anchored one
    holds one more copy of the actors, equal to them at the start."""
    key = jax.random.PRNGKey(0)
    plain, anchored = jax.eval_shape(make_trainer(TINY).init, key), jax.eval_shape(_anchored(0.4).init, key)
    assert plain.learner.anchor is None
    n_actor = len(jax.tree.leaves(plain.learner.actor))
    assert len(jax.tree.leaves(anchored.learner)) == len(jax.tree.leaves(plain.learner)) + n_actor
    assert jax.tree.structure(anchored.learner.anchor) == jax.tree.structure(anchored.learner.actor)


@pytest.mark.slow
def test_an_anchored_actor_stays_nearer_its_start_and_the_anchor_never_moves():
    key = jax.random.PRNGKey(0)
    trainer, plain = _anchored(100.0), make_trainer(TINY)
    start = trainer.init(key)
    assert leaves_equal(start.learner.anchor, start.learner.actor)
    ts, metrics = jit_run(trainer, donate=True)(jax.tree.map(jnp.copy, start), CHUNK)
    free, _ = jit_run(plain, donate=True)(jax.tree.map(jnp.copy, plain.init(key)), CHUNK)
    assert leaves_equal(ts.learner.anchor, start.learner.actor)
    assert not leaves_equal(ts.learner.actor, start.learner.actor)
    pull = np.asarray(metrics["losses/anchor"])
    assert np.all(pull[: TINY.batch_size - 1] == 0) and np.all(np.isfinite(pull)) and pull.max() > 0
    nets = make_networks(TINY, TINY.make_env_params())
    obs = ts.norm(start.obs) if normalises_actor_inputs(TINY) else start.obs  # as the actors read them

    def drift(actor):
        return float(jnp.mean((nets.mode(actor, obs) - nets.mode(start.learner.actor, obs)) ** 2))

    assert drift(ts.learner.actor) < 0.5 * drift(free.learner.actor)
