"""Recording one episode by name: the typical-success choice that Figure 12 and the GIFs use."""

from __future__ import annotations

import jax
import pytest


def test_a_typical_success_is_the_first_seed_that_succeeds_after_the_threshold():
    """Against a seed-by-seed loop of record_episode: with a threshold just above seed 0's duration,
    the recorded episode is the first later seed that succeeds at or after it; with none possible,
    seed 0's own; without a threshold, seed 0."""
    from uavsearch.episodes import record_policy, setup
    from uavsearch.evaluation.rollout import record_episode

    params, pol = setup("heuristic", "S0", "evasive")
    tries = 8
    recs = [record_episode(jax.random.PRNGKey(s), pol, params)[0] for s in range(tries)]
    seconds = [int(r.length) * params.dt for r in recs]
    threshold = seconds[0] + params.dt  # seed 0 cannot qualify
    expected = next((s for s in range(tries) if bool(recs[s].success) and seconds[s] >= threshold), 0)
    assert expected != 0, "the heuristic should succeed after seed 0's duration in one of 8 episodes"

    ep = record_policy("heuristic", "S0", "evasive", 0, min_success_s=threshold, tries=tries)
    assert ep["seed"] == expected and ep["outcome"] == "success"
    assert len(ep["states"]) == int(recs[expected].length) + 1 and f"seed {expected}: success" in ep["title"]
    assert record_policy("heuristic", "S0", "evasive", 0, min_success_s=1e9, tries=tries)["seed"] == 0
    plain = record_policy("heuristic", "S0", "evasive", 0)
    assert plain["seed"] == 0 and len(plain["states"]) == int(recs[0].length) + 1
    with pytest.raises(ValueError, match="tries=0"):
        record_policy("heuristic", "S0", "evasive", 0, min_success_s=1.0, tries=0)
