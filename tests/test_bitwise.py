"""Environment rollouts and heuristic episodes are bitwise the recorded ones (tests/bitwise.py).

The digests (tests/data/bitwise.json) were written by `python -m tests.bitwise --record` at the
commit the file names; the trainings' digests are checked in tests/algorithms/test_contract.py.
"""

import pytest

from tests import bitwise

@pytest.mark.parametrize("scenario,evader", bitwise.ENV_CASES)
def test_env_rollout_is_bitwise_the_recorded_one(scenario, evader):
    assert bitwise.digest(bitwise.env_rollout(scenario, evader)) == bitwise.expect(f"env/{scenario}/{evader}")


@pytest.mark.parametrize("scenario,evader", bitwise.HEURISTIC_CASES)
def test_heuristic_episodes_are_bitwise_the_recorded_ones(scenario, evader):
    assert bitwise.digest(bitwise.heuristic_episodes(scenario, evader)) == bitwise.expect(f"heuristic/{scenario}/{evader}")
