"""One registry of what `evaluate`, `render` and `train` can run by name: fixed policies and trainable algorithms."""

from __future__ import annotations

import dataclasses
import json
import pathlib
from typing import Callable

import jax

from uavsearch import stored
from uavsearch.algorithms.common import checkpoint
from uavsearch.algorithms.common.checkpoint import saved_tree
from uavsearch.algorithms.common.rundir import PolicySpec
from uavsearch.algorithms.common.compat import read_saved
from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.policy import Policy, random_policy
from uavsearch.algorithms.maddpg.config import MADDPGConfig
from uavsearch.algorithms.maddpg.train import make_trainer as make_maddpg_trainer
from uavsearch.algorithms.mappo.config import MAPPOConfig
from uavsearch.algorithms.mappo.train import make_trainer as make_mappo_trainer
from uavsearch.algorithms.sac.config import VARIANTS, SACConfig
from uavsearch.algorithms.common.team import flies_any_team, for_scenario
from uavsearch.algorithms import pretrained
from uavsearch.algorithms.sac.train import make_trainer as make_sac_trainer
from uavsearch.env.params import policy_interface
from uavsearch.evaluation.rollout import scripted

POLICIES: dict[str, Callable[..., Policy]] = {"random": random_policy, "heuristic": make_heuristic}
# algorithm name -> (config dataclass, make_trainer(config, env_params=None))
TRAINERS: dict[str, tuple[type, Callable]] = {
    **{name: (SACConfig, make_sac_trainer) for name in VARIANTS},
    "mappo": (MAPPOConfig, make_mappo_trainer),
    "maddpg": (MADDPGConfig, make_maddpg_trainer),
}
ALGORITHMS: tuple[str, ...] = tuple(TRAINERS)
# the tiny size of every trainer, for the tests and `reproduce --quick` (the plumbing, not learning)
TINY_FIELDS = {"buffer_size": 400, "batch_size": 16, "hidden": 16, "gat_features": 4, "eval_episodes": 2}
TINY_ROLLOUT_FIELDS = {"num_envs": 4, "rollout_steps": 20, "epochs": 2, "minibatches": 2}  # the on-policy trainers'


def tiny_fields(algo: str) -> dict:
    """The TINY_FIELDS that the algorithm's config has (and TINY_ROLLOUT_FIELDS for a trainer of rollouts:
    the off-policy trainers keep their own num_envs)."""
    names = {f.name for f in dataclasses.fields(TRAINERS[algo][0])}
    fields = {**TINY_FIELDS, **(TINY_ROLLOUT_FIELDS if "rollout_steps" in names else {})}
    return {k: v for k, v in fields.items() if k in names}


def make_config(algo: str, **fields):
    """The config dataclass of an algorithm with the given fields (ValueError names a bad algo)."""
    if algo not in TRAINERS:
        raise ValueError(f"algo={algo!r} is unknown; valid: {', '.join(ALGORITHMS)}")
    return TRAINERS[algo][0](algo=algo, **fields).validate()


def weights_shape(config, seed: int):
    """The shapes of the acting weights a config's trainer makes, traced without its imitation start: the
    imitated actors have the fresh ones' shapes, and tracing every DAgger round to read them cost each
    `evaluate` of an imitation-started policy seconds."""
    def shapes():
        bare = TRAINERS[config.algo][1](dataclasses.replace(config, imitation="none"))
        return bare.weights(jax.eval_shape(bare.init, jax.random.PRNGKey(seed)))

    return stored.value("weights_shape", (config, seed), shapes)


def load_run(spec: str, check: Callable | None = None):
    """(trainer, weights) of a run directory's best checkpoint, its last with 'runs/x:last', one of its
    top candidates with 'runs/x:step_N', the imitated actors it started from with 'runs/x:start', or a
    policy shipped in the package with 'pretrained:NAME' (see algorithms/pretrained.py).

    `check(trainer)`, if given, runs before anything is traced or read from the checkpoint (it may raise).
    A damaged checkpoint is a ValueError naming its file and the run's intact checkpoints."""
    if spec.startswith(pretrained.PREFIX):
        spec = f"{pretrained.run_dir(spec)}:best"
    named = PolicySpec.parse(spec, scripted=())
    which, run = named.checkpoint, named.run
    run_dir = run.path
    if not run.config.exists():
        raise ValueError(f"policy={spec!r} is neither a policy name nor a run directory with a config.json")
    fields = read_saved(json.loads(run.config.read_text()))
    seed = fields.pop("seed")
    config = make_config(**fields)
    trainer = TRAINERS[config.algo][1](config)
    ckpt = run.checkpoint(which)
    if not checkpoint.present(ckpt):
        raise ValueError(f"policy={spec!r}: no {which} checkpoint in {run_dir} yet")
    if check is not None:
        check(trainer)
    try:
        if which != "last":
            weights, _, _ = checkpoint.load(ckpt, weights_shape(config, seed))
        else:
            tree, _, _ = checkpoint.load(ckpt, saved_tree(jax.eval_shape(trainer.init, jax.random.PRNGKey(seed))))
            weights = trainer.weights(tree)
    except checkpoint.DamagedCheckpoint as e:
        raise ValueError(f"policy={spec!r}: {e}; {checkpoint.intact_note(run_dir, 'evaluate')}") from None
    return trainer, weights


def resolve(name: str, params) -> tuple[object, Policy]:
    """(env params, policy) for a policy name, a run directory or `pretrained:NAME`, in a scenario's parameters.

    A trained policy may adjust the parameters: with another number of searchers than it was
    trained with, each searcher observes as many teammates as in training (see common/team.py); it
    observes and acts as in training (`params.policy_interface`: observation extras, action mapping).
    """
    if name in POLICIES:
        return params, POLICIES[name](params)
    params, make_policy, weights = resolve_weights(name, params)
    return params, make_policy(weights)


def resolve_builder(name: str, params) -> tuple[object, object, object]:
    """(env params, build, weights) of any policy name, `build(weights, env) -> Policy` hashable and holding no
    world, so that one compiled rollout serves every world of a spec (`rollout.evaluate_in`); the parameters
    adjusted as `resolve` does."""
    if name in POLICIES:
        return params, scripted(POLICIES[name]), ()
    params, make_policy, weights = resolve_weights(name, params)
    return params, make_policy.world_builder(), weights


def check_team(name: str, trainer, params) -> None:
    """Whether the policy of `trainer` can fly the team of `params`: a ValueError naming both
    team sizes where it cannot (too few searchers to fill the teammates it observes), a one-line warning
    where it runs outside what it was trained on (more searchers)."""
    n, m, seen = trainer.env_params.n_agents, params.n_agents, trainer.env_params.n_teammates
    any_team = flies_any_team(trainer.config)
    if m - 1 < seen and not any_team:
        raise ValueError(f"policy={name!r} was trained with {n} searchers and observes {seen} teammates; this world "
                         f"has {m} searcher{'s' * (m != 1)}, so it needs at least {seen + 1}")  # fmt: skip
    family = trainer.config.family()
    trained = range(family[0].team[0], family[0].team[1] + 1) if family else (n,)  # a family's worlds: 2-6
    if m not in trained:
        from uavsearch.notices import warn

        how = ("one entity actor, every teammate observed" if any_team else
               "one shared actor" if trainer.config.share_actor else f"searcher i uses actor i mod {n}")  # fmt: skip
        warn(f"policy {name!r} was trained with {n} searchers and flies {m} here ({how}): outside what it was trained on")


def resolve_weights(name: str, params) -> tuple[object, object, object]:
    """(env params, make_policy, weights) of a trained policy (a run directory or `pretrained:NAME`),
    whose policy is make_policy(weights), as `resolve` adjusts the parameters. With the weights as
    an argument (`rollout.evaluate_weights`), every checkpoint of one config evaluates with one
    compiled program, where a policy holding its weights compiles one program per checkpoint."""
    if name in POLICIES:
        raise ValueError(f"policy={name!r} is scripted: it has no weights")
    if name in TRAINERS:
        raise ValueError(f"policy={name!r} is an algorithm; train it first and pass the run directory")
    if "/" not in name and ":" not in name and not pathlib.Path(name).is_dir():
        valid = [*POLICIES, *(pretrained.PREFIX + n for n in pretrained.names())]
        raise ValueError(f"policy={name!r} is unknown; valid: {', '.join(valid)} or a run directory")
    trainer, weights = load_run(name, check=lambda t: check_team(name, t, params))
    trained = trainer.env_params.n_agents
    params = for_scenario(params, trained, flies_any_team(trainer.config))
    params = params.replace(**policy_interface(trainer.env_params))
    return params, trainer.policy.for_params(params), weights
