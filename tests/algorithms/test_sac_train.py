"""The SAC trainer: determinism, seeds under vmap, one compilation, exact resume, what replay stores."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.algorithms.common import checkpoint
from uavsearch.algorithms.common.runner import RunDirError, train_run
from uavsearch.algorithms.common.trainer import library_dots_only
from uavsearch.algorithms.sac.config import SACConfig
from uavsearch.algorithms.sac.train import make_train, make_trainer
from uavsearch.env.scenarios import make
from tests.helpers import leaves_equal

TINY = SACConfig(
    steps=120, buffer_size=400, batch_size=16, hidden=16, gat_features=4, eval_every=60, eval_episodes=2
)


@pytest.fixture(scope="module")
def tiny_train():
    """The jitted pure train function of the tiny NGASAC config."""
    return jax.jit(make_train(TINY))


def test_same_seed_same_parameters_and_updates_happen(tiny_train):
    s1, m1 = tiny_train(jax.random.PRNGKey(0))
    s2, _ = tiny_train(jax.random.PRNGKey(0))
    assert leaves_equal(s1.learner, s2.learner)
    s3, _ = tiny_train(jax.random.PRNGKey(1))
    assert not leaves_equal(s1.learner.actor, s3.learner.actor)
    init = make_trainer(TINY).init(jax.random.PRNGKey(0))
    assert not leaves_equal(init.learner.critic, s1.learner.critic) and not leaves_equal(
        init.learner.critic, s1.learner.target
    )
    # updates start once one batch is stored: step 16 of 120
    q = np.asarray(m1["losses/q"])
    assert np.all(q[: TINY.batch_size - 1] == 0) and np.all(q[TINY.batch_size :] > 0)
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree.leaves((s1.learner, m1)))
    assert tiny_train._cache_size() == 1  # two seeds, one compilation


def test_vmap_over_seeds_equals_solo_runs(tiny_train):
    """Equal up to float rounding: vmapped reductions add in another order, and 100 updates amplify it.

    The first 40 steps agree to 1e-4 (losses, rewards, episode ends); the final parameters stay
    within 5% of each other per seed, while the two seeds differ by far more than that.
    """
    keys = jnp.stack([jax.random.PRNGKey(0), jax.random.PRNGKey(1)])
    both, m_both = jax.jit(jax.vmap(make_train(TINY)))(keys)
    solos = [tiny_train(k) for k in keys]
    for i, (solo, m_solo) in enumerate(solos):
        early = slice(0, 40)
        for k in ("losses/q", "losses/actor", "train/reward"):
            np.testing.assert_allclose(
                np.asarray(m_both[k][i, early]), np.asarray(m_solo[k][early]), rtol=1e-4, atol=1e-4
            )
        np.testing.assert_array_equal(
            np.asarray(m_both["train/done"][i, early]), np.asarray(m_solo["train/done"][early])
        )
        for x, y in zip(jax.tree.leaves(solo.learner.actor), jax.tree.leaves(both.learner.actor)):
            np.testing.assert_allclose(np.asarray(y[i]), np.asarray(x), rtol=5e-2, atol=5e-3)
    gap = max(
        float(jnp.max(jnp.abs(a - b)))
        for a, b in zip(
            jax.tree.leaves(solos[0][0].learner.actor), jax.tree.leaves(solos[1][0].learner.actor)
        )
    )
    assert gap > 0.1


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


def test_resume_continues_exactly(tmp_path):
    trainer = make_trainer(TINY)
    straight = tmp_path / "straight"
    train_run(trainer, straight, seed=0, progress=False, tensorboard=False)
    split = tmp_path / "split"
    meta = train_run(trainer, split, seed=0, progress=False, tensorboard=False, stop_after=60)
    assert meta["step"] == 60 and not meta["finished"]
    meta = train_run(trainer, split, seed=0, progress=False, tensorboard=False)  # state comes from disk
    assert meta["step"] == 120 and meta["finished"]
    template = jax.eval_shape(trainer.init, jax.random.PRNGKey(0))._replace(replay=None)
    a, extra_a, _ = checkpoint.load(straight / "checkpoints" / "last", template)
    b, extra_b, _ = checkpoint.load(split / "checkpoints" / "last", template)
    assert leaves_equal(a, b) and all(np.array_equal(extra_a[k], extra_b[k]) for k in extra_a)
    lines = [json.loads(x) for x in (split / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in lines] == [60, 120] and "eval/success_rate" in lines[-1]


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


def test_a_config_field_added_later_resumes_at_its_default(tmp_path):
    trainer = make_trainer(TINY)
    run = tmp_path / "run"
    train_run(trainer, run, seed=0, progress=False, tensorboard=False, stop_after=60)
    saved = json.loads((run / "config.json").read_text())
    del saved["env_set"]  # as written before the field existed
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


def test_the_trainers_compiler_options_change_only_rounding(tiny_train):
    """NGASAC's update jitted with its XLA options equals the update with XLA's defaults to 1e-5."""
    trainer = make_trainer(TINY)
    assert trainer.compiler_options == (library_dots_only() if jax.default_backend() == "cpu" else {})
    state, _ = tiny_train(jax.random.PRNGKey(0))
    key = jax.random.PRNGKey(3)
    ours = jax.jit(trainer.update, compiler_options=trainer.compiler_options or None)(state, key)
    default = jax.jit(trainer.update)(state, key)
    for a, b in zip(jax.tree.leaves(ours), jax.tree.leaves(default)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-5)
