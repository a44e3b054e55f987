"""The environment after the spec/world split flies the recorded episodes (tests/trajectories.py, recorded
before it), in the worlds grouped as `evaluate --scenarios` groups them (for the heuristic S0-S3 in one spec, S4 and S5
apart; for a learned policy, which observes two teammates whatever the team, S0-S4 in one of four slots).

What changed in the arithmetic: the world's values are inputs of the program rather than constants, so
XLA no longer folds what depended on them alone (the first observation, for one), and a world beside
others has more obstacle slots, which reorders some floating-point sums. The heuristic's episodes are
the same: identical outcomes, positions within a millimetre (measured: at most 0.12 mm). A network
policy amplifies a last-bit change of its input until its episodes part ways after some steps (9 at
the earliest, measured); its first steps are held here, and its outcome statistics by the shipped
policies' reported 1000-episode successes (tests/algorithms/test_pretrained.py, within a point).
"""

import numpy as np
import pytest

from tests import trajectories as T
from uavsearch.algorithms.registry import resolve_builder
from uavsearch.env.make import make
from uavsearch.env.world import group_by_spec

RECORDED = T.load()
FIRST_STEPS = 5


def _spec(policy: str, scenario: str, evader: str):
    """The spec `evaluate --scenarios S0 ... S5` runs a case in."""
    worlds = [resolve_builder(policy, make(s, evader))[0] for s in T.SCENARIOS]
    return next(spec for spec, members in group_by_spec(worlds) if T.SCENARIOS.index(scenario) in members)


def _recorded(case) -> dict:
    """The recorded arrays of a case, by field."""
    prefix = T.case_key(*case) + "/"
    return {k[len(prefix):]: v for k, v in RECORDED.items() if k.startswith(prefix)}


@pytest.mark.parametrize("case", [c for c in T.cases() if c[0] == "heuristic"], ids=lambda c: T.case_key(*c))
def test_the_heuristic_flies_the_recorded_episodes(case):
    now, then = T.episodes(*case, spec=_spec(*case)), _recorded(case)
    for field in (*T.OUTCOMES, "phase", "done"):
        np.testing.assert_array_equal(now[field], then[field], err_msg=field)
    np.testing.assert_allclose(now["pos"], then["pos"], rtol=0, atol=1e-3)
    np.testing.assert_allclose(now["target_pos"], then["target_pos"], rtol=0, atol=1e-3)


@pytest.mark.parametrize("case", [c for c in T.cases() if c[0] != "heuristic"], ids=lambda c: T.case_key(*c))
def test_a_learned_policy_flies_the_recorded_first_steps(case):
    now, then = T.episodes(*case, spec=_spec(*case)), _recorded(case)
    k = FIRST_STEPS
    np.testing.assert_allclose(now["pos"][:, :k], then["pos"][:, :k], rtol=0, atol=1e-3)
    np.testing.assert_array_equal(now["phase"][:, :k], then["phase"][:, :k])
    # and the record is not trivially met: the episodes move
    assert np.abs(then["pos"][:, k] - then["pos"][:, 0]).max() > 10.0
