"""Training on a family of worlds (scenario family:train): the pool, the bookkeeping of worlds per episode,
MAPPO's masked surrogate, the run loop's evaluation on training worlds, exact extension (MAPPO and NGASAC),
a checkpoint flying any team, and what it refuses."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavsearch.algorithms.common.trainer import POOL_STREAM, training_env
from uavsearch.algorithms.mappo import losses
from uavsearch.algorithms.registry import TRAINERS, make_config
from uavsearch.cli import main
from uavsearch.env import worlds

TINY = dict(scenario="family:train", actor="entity", steps=200, num_envs=4, rollout_steps=50, eval_every=200,
            eval_episodes=4, world_pool=8, hidden=16)  # fmt: skip


@pytest.mark.parametrize(
    "fields,message",
    [(dict(scenario="family:test"), "held-out split: training draws family:train only"),
     (dict(scenario="family:train", evader="random"), "a family draws the evader of each world"),
     (dict(scenario="family:tran"), "split 'tran' is unknown"),
     (dict(world_sampling="learnability"), "world_sampling='learnability' draws a family's worlds")],
)  # fmt: skip
def test_what_cannot_train_on_a_family_is_named(fields, message):
    fields = {"algo": "mappo", **fields}
    with pytest.raises(ValueError, match=message):
        make_config(**fields)


def test_the_pool_is_fixed_valid_and_drawn_from_the_training_split_only():
    config = make_config("mappo", **TINY)
    pool = training_env(config, config.make_env_params())
    assert jax.tree.leaves(pool)[0].shape[0] == 8 and pool.spec.n_agents == 6 and pool.spec.n_obstacles == 25
    seeds = np.asarray(worlds.train_seeds(jax.random.PRNGKey(POOL_STREAM), 8))
    assert np.all(seeds % 10 != 0)  # never a held-out world's seed
    valid = jax.jit(jax.vmap(worlds.is_valid, in_axes=(0, None)), static_argnums=1)(pool, worlds.Family())
    assert np.all(np.asarray(valid))
    again = training_env(config, config.make_env_params())
    jax.tree.map(np.testing.assert_array_equal, pool, again)
    assert pool.spec.observed_teammates == 5  # every teammate of the six slots, as an entity actor does wherever it flies
    fixed_slot = make_config("mappo", **{**TINY, "actor": "mlp"})  # the two nearest, as on S0: it flies S0 too
    assert fixed_slot.make_env_params().n_teammates == 2
    from types import SimpleNamespace

    from uavsearch.algorithms.registry import check_team
    from uavsearch.env.make import make

    check_team("m", SimpleNamespace(env_params=fixed_slot.make_env_params(), config=fixed_slot), make("S0"))


def test_an_environment_changes_world_only_when_its_episode_ends_and_then_flies_the_new_one():
    trainer = TRAINERS["mappo"][1](make_config("mappo", **TINY))
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    run = jax.jit(trainer.run, static_argnums=1)
    moved = ended = 0
    for _ in range(4):  # one iteration (50 steps per environment) each
        after, _ = run(state, 200)
        t0, t1 = np.asarray(state.env.t), np.asarray(after.env.t)
        i0, i1 = np.asarray(state.world_index), np.asarray(after.world_index)
        went_on = t1 == t0 + 50  # no episode ended in these 50 steps
        assert np.all(i1[went_on] == i0[went_on])
        moved, ended = moved + int(np.sum(i1 != i0)), ended + int(np.sum(~went_on))
        # every environment's obstacles and searchers are its world's
        np.testing.assert_array_equal(np.asarray(after.env.obstacles), np.asarray(after.world.world.obstacles)[i1])
        active = np.asarray(after.world.world.active)[i1]
        assert np.all(np.asarray(after.obs)[~active] == 0.0)  # an absent searcher observes nothing
        state = after
    assert ended > 0 and moved > 0  # episodes ended, and some went on in another world (8 in the pool)


def test_learnability_weights_and_the_worlds_success_averages_by_hand():
    from uavsearch.algorithms.common.trainer import learnability_weights, update_world_success

    success = jnp.asarray([0.5, 1.0, 0.0, 0.2])
    np.testing.assert_allclose(np.asarray(learnability_weights(success)), [0.26, 0.01, 0.01, 0.17], rtol=1e-6)
    after = update_world_success(success, jnp.asarray([0, 3, 3]), jnp.asarray([True, True, False]),
                                 jnp.asarray([True, False, True]))  # fmt: skip
    np.testing.assert_allclose(np.asarray(after), [0.55, 1.0, 0.0, 0.18], rtol=1e-6)  # the third had not ended


def test_learnability_sampling_keeps_each_pooled_worlds_success_and_draws_by_it():
    config = make_config("mappo", **{**TINY, "world_sampling": "learnability"})
    trainer = TRAINERS["mappo"][1](config)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    np.testing.assert_array_equal(np.asarray(state.world_success), np.full(8, 0.5, np.float32))
    run = jax.jit(trainer.run, static_argnums=1)
    for _ in range(4):
        state, metrics = run(state, 200)
    success = np.asarray(state.world_success)
    ended = int(np.sum(np.asarray(metrics["train/done"])))
    assert ended > 0 and np.any(success != 0.5) and np.all((success >= 0.0) & (success <= 1.0))
    assert TRAINERS["mappo"][1](make_config("mappo", **TINY)).init(jax.random.PRNGKey(0)).world_success is None


def test_the_surrogate_and_the_means_count_the_active_searchers_only():
    rng = np.random.default_rng(0)
    new, old, adv = rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), rng.normal(size=5)
    active = np.array([[1, 1, 0], [1, 0, 0], [1, 1, 1], [1, 1, 0], [1, 0, 0]], bool)
    ratio = np.exp(new - old)
    per = np.minimum(ratio * adv[:, None], np.clip(ratio, 0.8, 1.2) * adv[:, None])
    got = losses.surrogate_loss(jnp.asarray(new), jnp.asarray(old), jnp.asarray(adv), 0.2, jnp.asarray(active))
    np.testing.assert_allclose(float(got), -per[active].mean(), rtol=1e-6)
    full = losses.surrogate_loss(jnp.asarray(new), jnp.asarray(old), jnp.asarray(adv), 0.2)
    np.testing.assert_allclose(float(full), -per.mean(), rtol=1e-6)
    assert float(losses.masked_mean(jnp.ones(3), jnp.zeros(3, bool))) == 0.0  # nothing active: no division by zero


# per algorithm: its own flags for a tiny run, and the evaluation period (a run is two of them)
FAMILY_RUNS = {"mappo": (["--num-envs", "4", "--rollout-steps", "50"], 200),
               "ngasac": (["--batch-size", "32", "--buffer-size", "1000"], 100)}  # fmt: skip


def _argv(run, algo: str, steps: int):
    extra, every = FAMILY_RUNS[algo]
    return ["train", "--algo", algo, "--scenario", "family:train", "--actor", "entity", "--steps", str(steps), *extra,
            "--eval-every", str(every), "--eval-episodes", "4", "--world-pool", "8", "--hidden", "16", "--no-lr-decay",
            "--no-progress", "--no-tensorboard", "--run-dir", str(run)]  # fmt: skip


@pytest.mark.parametrize("algo", FAMILY_RUNS)
def test_a_family_run_evaluates_on_training_worlds_extends_exactly_and_flies_any_team(tmp_path, algo):
    import json

    from uavsearch.algorithms.common import checkpoint
    from uavsearch.algorithms.registry import load_run
    from uavsearch.episodes import evaluate_policy, select_checkpoint
    from uavsearch.experiments.generalist import team_starts

    every = FAMILY_RUNS[algo][1]
    main(_argv(tmp_path / "straight", algo, 2 * every))
    main(_argv(tmp_path / "split", algo, every))
    main(_argv(tmp_path / "split", algo, 2 * every))  # the finished run extended
    rows = [json.loads(x) for x in (tmp_path / "straight" / "metrics.jsonl").read_text().splitlines()]
    assert [r["step"] for r in rows if "eval/success_rate" in r] == [every, 2 * every]
    a, b = (checkpoint._read(tmp_path / r / "checkpoints" / "last")[0] for r in ("straight", "split"))
    assert a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
    _, weights = load_run(str(tmp_path / "straight"))
    assert all(np.isfinite(np.asarray(x)).all() for x in jax.tree.leaves(weights))
    assert all(x.shape[0] != 6 or x.ndim == 1 for x in jax.tree.leaves(weights.actor))  # one actor, no slot axis
    chosen = select_checkpoint(tmp_path / "straight", "family:train", None, episodes=4)  # on training worlds
    assert set(chosen["candidates"]) == {every, 2 * every} and chosen["chosen"].startswith(str(tmp_path / "straight"))
    for n in (2, 6):  # the checkpoint flies S0 with either team
        metrics, _ = evaluate_policy(str(tmp_path / "straight"), "S0", None, 2, 0, starts=team_starts(n))
        assert 0.0 <= metrics["success_rate"] <= 1.0


def test_the_evader_speed_curriculum_rises_from_0_8_to_1_2_of_the_worlds_own_over_the_run():
    from uavsearch.algorithms.common.trainer import curriculum_world
    from uavsearch.env.make import make
    from uavsearch.env.world import bind

    env = bind(make("S0", "random"))
    config = make_config("mappo", evader="random", evader_speed_curriculum=True, steps=1000, num_envs=1, rollout_steps=1,
                         minibatches=1, eval_every=1000)  # fmt: skip
    for step, factor in ((0, 0.8), (250, 0.9), (500, 1.0), (1000, 1.2), (4000, 1.2)):
        assert float(curriculum_world(config, env, jnp.int32(step)).evader_speed) == pytest.approx(12.0 * factor)
    assert curriculum_world(make_config("mappo"), env, jnp.int32(0)) is env
    # one collection step of a run: the random evader moves speed * dt (1 s) unless every heading is blocked
    trainer = TRAINERS["mappo"][1](config)
    state = jax.jit(trainer.init)(jax.random.PRNGKey(0))
    run = jax.jit(trainer.run, static_argnums=1)
    for step, factor in ((0, 0.8), (500, 1.0)):
        start = state._replace(step=jnp.int32(step))
        moved = run(start, 1)[0].env.target_pos[0, 0] - start.env.target_pos[0, 0]
        assert float(jnp.linalg.norm(moved)) == pytest.approx(12.0 * factor, rel=1e-5)


@pytest.mark.slow  # two family programs compiled: about 40 s from an empty cache on one core
def test_a_pooled_step_equals_the_environments_own_auto_reset_followed_by_one_in_the_new_world():
    """pooled_step steps without env.core.step's auto-reset and resets an ended episode once, in its new world:
    the same outputs as core.step (auto-reset in the old world) whose ended episodes are then replaced."""
    from uavsearch import rng
    from uavsearch.algorithms.common.trainer import pick_worlds, pooled_reset, pooled_step
    from uavsearch.env.core import critic_inputs, reset, step

    config = make_config("mappo", **TINY)
    pool = training_env(config, config.make_env_params())
    e = 6
    _, states, idx, _ = pooled_reset(jax.random.PRNGKey(0), pool, e)
    states = states._replace(t=jnp.where(jnp.arange(e) % 2 == 0, 139, 5).astype(jnp.int32))  # half of them end now
    actions = jax.random.uniform(jax.random.PRNGKey(1), (e, 6, 2), minval=-1.0, maxval=1.0)
    key = jax.random.PRNGKey(2)

    def former(key, states, actions, idx):
        from uavsearch.env.dynamics import scale_actions

        k_env, k_pick, k_reset = rng.split(key, 3)
        envs = pick_worlds(pool, idx)
        obs, st, reward, term, trunc, info = jax.vmap(step)(rng.split(k_env, e), states,
                                                            jax.vmap(scale_actions)(actions, envs), envs)
        done = term | trunc
        idx2 = jnp.where(done, jax.random.randint(k_pick, (e,), 0, 8), idx)
        fresh = pick_worlds(pool, idx2)
        obs0, st0 = jax.vmap(reset)(rng.split(k_reset, e), fresh)
        g0, graph0 = jax.vmap(critic_inputs)(st0, fresh)
        at_end = lambda a, b: jnp.where(done.reshape(done.shape + (1,) * (a.ndim - 1)), a, b)  # noqa: E731
        info = {**info, "global_state": at_end(g0, info["global_state"]),
                "graph": jax.tree.map(at_end, graph0, info["graph"])}
        return at_end(obs0, obs), jax.tree.map(at_end, st0, st), reward, term, trunc, info, idx2

    want = jax.jit(former)(key, states, actions, idx)
    got = jax.jit(lambda *a: pooled_step(*a)[:7])(key, states, actions, pool, idx)
    assert np.asarray(want[3] | want[4]).sum() == 3  # the three that ended
    for g, w in zip(jax.tree.leaves(got), jax.tree.leaves(want)):
        if np.issubdtype(np.asarray(w).dtype, np.floating):
            np.testing.assert_allclose(np.asarray(g), np.asarray(w), rtol=1e-6, atol=1e-5)
        else:
            np.testing.assert_array_equal(np.asarray(g), np.asarray(w))
    assert set(got[5]) == set(want[5])
