"""Pretrained policies: the shipped ones reproduce their reports, `ship` copies exactly what a report chose."""

from __future__ import annotations

import json
import math

import jax
import jax.numpy as jnp
import pytest

from uavsearch.algorithms import pretrained
from uavsearch.algorithms.common import checkpoint
from uavsearch.algorithms.common.runner import run_config
from uavsearch.algorithms.registry import load_run, resolve
from uavsearch.env.make import make
from tests import bitwise
from tests.helpers import leaves_equal, tiny_trainer


def test_the_package_ships_pretrained_policies():
    assert {"mappo-evasive", "mappo-random", "ngasac-evasive", "ngasac-random", "mappo-family", "ngasac-family"} <= set(pretrained.names())


@pytest.mark.parametrize("name", pretrained.names())
def test_a_shipped_policy_gives_its_reported_success_exactly(name):
    """Offline, from the package alone: the report's own episodes (count and seed) give its success rate."""
    from uavsearch.episodes import evaluate_policy

    r = pretrained.reported(name)
    metrics, _ = evaluate_policy(pretrained.PREFIX + name, r["scenario"], r["evader"], r["episodes"], r["seed"])
    here = bitwise.recorded()["pretrained_success"]  # another CPU rounds the actors' dots otherwise (tests/bitwise.py)
    if here is not None and name in here:  # exactly what this machine recorded at this code
        assert metrics["success_rate"] == here[name]
    n = r["episodes"]  # on any machine, within the bound below of the report (counted in episodes: no float edge)
    found, reported = round(metrics["success_rate"] * n), round(r["success_rate"] * n)
    assert abs(found - reported) <= foreign_bound(n, r["success_rate"]), (found, reported)


def foreign_bound(n: int, p: float) -> int:
    """Successes by which n episodes of a policy with success rate p may differ on a machine that rounds
    otherwise: the rounding moves the trajectories apart, so its n episodes are another sample of the policy,
    and two independent binomial counts differ by more than 4 standard deviations of their difference,
    4 sqrt(2 n p (1 - p)), about once in 16,000 (a policy that broke falls far further)."""
    return math.ceil(4 * math.sqrt(2 * n * p * (1 - p)))


def test_the_foreign_machine_bound_by_hand():
    assert foreign_bound(1000, 0.921) == 49  # 4 sqrt(2000 * 0.921 * 0.079) = 4 * 12.063 = 48.25
    assert foreign_bound(1000, 0.5) == 90 and foreign_bound(1000, 1.0) == 0  # 4 sqrt(500) = 89.44


def test_an_unknown_pretrained_name_is_a_clear_error():
    with pytest.raises(ValueError, match=r"policy='pretrained:nope' is unknown; valid pretrained policies: .*pretrained:mappo-evasive"):
        resolve("pretrained:nope", make("S0", "evasive"))


def test_ship_copies_the_chosen_checkpoint_and_never_replaces_silently(tmp_path):
    """A hand-made run directory: the chosen candidate (step_2000) differs from the run's best."""
    trainer, run = tiny_trainer("mappo"), tmp_path / "runs" / "tiny"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps(run_config(trainer, 0)))
    shapes = trainer.weights(jax.eval_shape(trainer.init, jax.random.PRNGKey(0)))
    filled = lambda v: jax.tree.map(lambda s: jnp.full(s.shape, v, s.dtype), shapes)  # noqa: E731
    checkpoint.save(run / "checkpoints" / "top" / "step_2000", filled(1), meta={"step": 2000})
    checkpoint.save(run / "checkpoints" / "best", filled(2), meta={"step": 4000})
    report = tmp_path / "report"
    report.mkdir()
    metrics = {"results": {"mappo": {"success_rate": 0.5, "episodes": 2}}, "meta": {"selection": {"chosen": "runs/tiny:step_2000"},
               "eval_seed": 0, "train_command": "uavsearch train --algo mappo"}}  # fmt: skip
    (report / "metrics.json").write_text(json.dumps(metrics))
    (report / "table.md").write_text("| table |\n")
    root = tmp_path / "pretrained"
    out = pretrained.ship(report, "tiny", root=root, runs_root=tmp_path)
    assert pretrained.names(root) == ["tiny"]
    (_, shipped), (_, chosen), (_, best) = load_run(f"{out}:best"), load_run(f"{run}:step_2000"), load_run(f"{run}:best")
    assert leaves_equal(shipped, chosen) and not leaves_equal(shipped, best)
    assert pretrained.reported("tiny", root)["success_rate"] == 0.5
    with pytest.raises(FileExistsError, match="pretrained policy 'tiny' exists"):
        pretrained.ship(report, "tiny", root=root, runs_root=tmp_path)
    pretrained.ship(report, "tiny", root=root, runs_root=tmp_path, force=True)
    with pytest.raises(ValueError, match="name='a/b' must be a plain name"):
        pretrained.ship(report, "a/b", root=root, runs_root=tmp_path)
