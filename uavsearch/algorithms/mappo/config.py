"""MAPPO's configuration. The paper gives no baseline hyperparameters; each choice is listed in the README."""

from __future__ import annotations

import dataclasses
from typing import Literal

from uavsearch.algorithms.common.config import RunConfig


@dataclasses.dataclass(frozen=True)
class MAPPOConfig(RunConfig):
    """MAPPO: squashed-Gaussian actors per searcher, a value on the global state, GAE, clipped surrogate."""

    algo: Literal["mappo"] = "mappo"
    """mappo"""
    num_envs: int = 10
    """parallel environments collected in one vmapped scan (choice)"""
    rollout_steps: int = 100
    """steps per environment per iteration: an iteration is num_envs * rollout_steps env steps (choice)"""
    epochs: int = 10
    minibatches: int = 4
    clip: float = 0.2
    """surrogate clip epsilon"""
    value_clip: float = 0.2
    entropy_coef: float = 0.01
    gae_lambda: float = 0.95
    lr_actor: float = 3e-4
    lr_critic: float = 3e-4
    max_grad_norm: float = 0.5

    @property
    def batch_steps(self) -> int:
        """Environment steps per iteration."""
        return self.num_envs * self.rollout_steps

    def validate(self) -> "MAPPOConfig":
        """Raise a ValueError naming the first bad field."""
        self.check(("mappo",), positive=("num_envs", "rollout_steps", "epochs", "minibatches", "max_grad_norm"),
                   unit=("clip", "value_clip", "gae_lambda"), rates=("lr_actor", "lr_critic"))  # fmt: skip
        if self.entropy_coef < 0:
            raise ValueError(f"entropy_coef={self.entropy_coef!r} must be >= 0")
        for name in ("steps", "eval_every"):
            if getattr(self, name) % self.batch_steps:
                raise ValueError(f"{name}={getattr(self, name)!r} must be a multiple of num_envs * rollout_steps "
                                 f"= {self.batch_steps}")  # fmt: skip
        if self.batch_steps % self.minibatches:
            raise ValueError(f"minibatches={self.minibatches!r} must divide num_envs * rollout_steps = {self.batch_steps}")
        return self
