"""MADDPG's configuration. The paper gives no baseline hyperparameters; each choice is listed in the README."""

from __future__ import annotations

import dataclasses
from typing import Literal

from uavsearch.algorithms.common.config import RunConfig


@dataclasses.dataclass(frozen=True)
class MADDPGConfig(RunConfig):
    """MADDPG: per-searcher tanh actors, one centralised critic on joint obs+action, target networks."""

    algo: Literal["maddpg"] = "maddpg"
    """maddpg"""
    buffer_size: int = 500_000
    batch_size: int = 256
    tau: float = 0.01
    lr_actor: float = 1e-4
    """choice: NGASAC's actor rate (Table 2), so that the comparison changes the algorithm only"""
    lr_critic: float = 1e-3
    """choice: NGASAC's critic rate (Table 2)"""
    noise_std: float = 0.1
    """std of the Gaussian exploration noise on actions in [-1, 1] (choice)"""

    def validate(self) -> "MADDPGConfig":
        """Raise a ValueError naming the first bad field."""
        self.check(("maddpg",), positive=("buffer_size", "batch_size"), unit=("tau",), rates=("lr_actor", "lr_critic"))
        if self.noise_std < 0:
            raise ValueError(f"noise_std={self.noise_std!r} must be >= 0")
        if self.batch_size > self.buffer_size:
            raise ValueError(f"batch_size={self.batch_size} must not exceed buffer_size={self.buffer_size}")
        return self
