"""MAPPO's configuration. The paper gives no baseline hyperparameters; each choice is listed in docs/choices.md."""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Literal

from uavsearch.algorithms.common.config import RunConfig


@dataclasses.dataclass(frozen=True)
class MAPPOConfig(RunConfig):
    """MAPPO: squashed-Gaussian actors per searcher, a value on the global state, GAE, clipped surrogate."""

    POSITIVE: ClassVar[tuple[str, ...]] = (*RunConfig.POSITIVE, "num_envs", "rollout_steps", "epochs", "minibatches",
                                           "max_grad_norm", "lr_actor", "lr_critic", "seq_len")  # fmt: skip
    NONNEGATIVE: ClassVar[tuple[str, ...]] = (*RunConfig.NONNEGATIVE, "entropy_coef", "anchor_weight")
    UNIT: ClassVar[tuple[str, ...]] = (*RunConfig.UNIT, "clip", "value_clip", "gae_lambda")

    algo: Literal["mappo"] = "mappo"
    """mappo"""
    num_envs: int = 10
    """parallel environments collected in one vmapped scan (choice)"""
    rollout_steps: int = 100
    """steps per environment per iteration: an iteration is num_envs * rollout_steps env steps (choice)"""
    epochs: int = 10
    """passes over each rollout"""
    minibatches: int = 4
    """minibatches per epoch"""
    clip: float = 0.2
    """surrogate clip epsilon"""
    value_clip: float = 0.2
    """value-update clip, in the value's standard units with value_norm, else in return units"""
    value_norm: bool = True
    """the value learns standardised returns (running mean and std of the returns, as current MAPPO practice)"""
    entropy_coef: float = 0.01
    """weight of the policy's entropy bonus"""
    gae_lambda: float = 0.95
    """lambda of generalised advantage estimation"""
    lr_actor: float = 3e-4
    """actor learning rate"""
    lr_critic: float = 3e-4
    """critic learning rate"""
    max_grad_norm: float = 0.5
    """clip of each gradient's global norm"""
    memory: Literal["none", "gru"] = "none"
    """none | gru: a GRU core in the actor, reset at each episode's start, reading the previous action and the start
    flag (networks/recurrent.py); learnt on chunks of seq_len steps replayed from the carry of their first step"""
    seq_len: int = 25
    """with memory gru, the length of the training sequences a rollout is cut into (it must divide rollout_steps)"""
    anchor_weight: float = 0.0
    """a pull of the actors' deterministic actions towards their start's (the imitated actors with --imitation
    dagger), as TD3+BC's behaviour term (`common/anchor.py`), beside the surrogate on standardised advantages;
    0: none (choice, beyond the paper)"""

    @property
    def batch_steps(self) -> int:
        """Environment steps per iteration."""
        return self.num_envs * self.rollout_steps

    def errors(self) -> list[str]:
        """RunConfig's checks, and a budget and evaluation period that split into whole iterations."""
        out = super().errors()
        if self.num_envs <= 0 or self.rollout_steps <= 0 or self.minibatches <= 0:
            return out
        for name in ("steps", "eval_every"):
            if getattr(self, name) % self.batch_steps:
                out.append(f"{name}={getattr(self, name)!r} must be a multiple of num_envs * rollout_steps = {self.batch_steps}")
        if self.memory == "none" and self.batch_steps % self.minibatches:
            out.append(f"minibatches={self.minibatches!r} must divide num_envs * rollout_steps = {self.batch_steps}")
        if self.memory == "gru" and self.seq_len > 0:
            if self.rollout_steps % self.seq_len:
                out.append(f"seq_len={self.seq_len!r} must divide rollout_steps={self.rollout_steps!r}")
            elif self.sequences % self.minibatches:
                out.append(f"minibatches={self.minibatches!r} must divide the {self.sequences} sequences of a rollout "
                           f"(num_envs * rollout_steps / seq_len)")
            if self.imitation != "none":
                out.append(f"imitation={self.imitation!r} imitates step by step: it needs memory none")
        if self.memory == "gru" and self.anchor_weight > 0:
            out.append(f"anchor_weight={self.anchor_weight!r} pulls towards the start step by step: "
                       "it needs memory none")
        return out

    @property
    def sequences(self) -> int:
        """With memory gru, the training sequences of one rollout."""
        return self.num_envs * self.rollout_steps // self.seq_len
