"""One registry of the policies that `evaluate` and `render` can run by name."""

from __future__ import annotations

from typing import Callable

from uavsearch.algorithms.heuristic.policy import make_heuristic
from uavsearch.algorithms.policy import Policy, random_policy

POLICIES: dict[str, Callable[..., Policy]] = {"random": random_policy, "heuristic": make_heuristic}
ALGORITHMS: tuple[str, ...] = ()  # trainable algorithms register here


def load_policy(name: str, params) -> Policy:
    """Build a policy by name for a scenario's parameters."""
    if name not in POLICIES:
        raise ValueError(f"policy={name!r} is unknown; valid: {', '.join(POLICIES)}")
    return POLICIES[name](params)
