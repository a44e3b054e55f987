"""MADDPG's configuration. The paper gives no baseline hyperparameters; each choice is listed in docs/choices.md."""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Literal

from uavsearch.algorithms.common.config import OffPolicyConfig


@dataclasses.dataclass(frozen=True)
class MADDPGConfig(OffPolicyConfig):
    """MADDPG: per-searcher tanh actors, one centralised critic on joint obs+action, target networks.

    Replay, batch, tau and the two learning rates are NGASAC's (Table 2, a choice for the baseline),
    so that the comparison changes the algorithm only.
    """

    NONNEGATIVE: ClassVar[tuple[str, ...]] = (*OffPolicyConfig.NONNEGATIVE, "noise_std")

    algo: Literal["maddpg"] = "maddpg"
    """maddpg"""
    noise_std: float = 0.1
    """std of the Gaussian exploration noise on actions in [-1, 1] (choice)"""
