"""The reward alignment check: under the default reading the heuristic planner out-earns both scripted farmers."""

import pytest

from uavsearch.env import make
from uavsearch.experiments.alignment import aligned, check

EPISODES = 100


def test_default_reading_pays_the_heuristic_more_than_either_farmer():
    figures = check(make("S0", "evasive"), EPISODES, 0.95)
    assert aligned(figures), figures
    # the farmers do what they are for: the stall finishes less often and spends longer focused
    assert figures["stall"]["success"] < figures["heuristic"]["success"] - 0.2, figures
    assert figures["stall"]["focused_steps"] > 2 * figures["heuristic"]["focused_steps"], figures


@pytest.mark.slow
def test_paper_reading_pays_the_stall_more_than_the_heuristic():
    figures = check(make("S0", "evasive", reward="paper"), EPISODES, 0.95)
    assert not aligned(figures), figures
    assert figures["stall"]["after_detection"] > figures["heuristic"]["after_detection"], figures
