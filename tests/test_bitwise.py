"""Environment rollouts and heuristic episodes are bitwise the recorded ones (tests/bitwise.py).

The digests (tests/data/bitwise.json) were written by `python -m tests.bitwise --record` at the
commit the file names, at XLA's default flags: `make test` runs the tests marked `exact` (these, the
recorded trajectories, the shipped policies' exact successes) in a pytest run of their own at those
flags, and the rest of the suite at -O0 (see the Makefile).
"""

import pytest

from tests import bitwise
from uavsearch.algorithms.registry import ALGORITHMS

pytestmark = pytest.mark.exact


@pytest.mark.parametrize("scenario,evader", bitwise.ENV_CASES)
def test_env_rollout_is_bitwise_the_recorded_one(scenario, evader):
    assert bitwise.digest(bitwise.env_rollout(scenario, evader)) == bitwise.expect(f"env/{scenario}/{evader}")


@pytest.mark.parametrize("scenario,evader", bitwise.HEURISTIC_CASES)
def test_heuristic_episodes_are_bitwise_the_recorded_ones(scenario, evader):
    assert bitwise.digest(bitwise.heuristic_episodes(scenario, evader)) == bitwise.expect(f"heuristic/{scenario}/{evader}")


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_a_tiny_training_is_bitwise_the_recorded_one(algo, tmp_path):
    now = bitwise.training(algo, tmp_path / algo)
    assert now == {k: bitwise.expect(f"train/{algo}/{k}") for k in now}
