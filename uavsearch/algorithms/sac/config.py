"""The configuration of the SAC family; every default is Table 2 of the paper unless marked a choice."""

from __future__ import annotations

import dataclasses
from typing import Literal

Algo = Literal["ngasac", "ablation1", "ablation2", "masac"]
# the two switches behind the four names (§5.5, Table 5): planar flows in the actor, MHGAT in the critic
VARIANTS: dict[str, tuple[bool, bool]] = {
    "ngasac": (True, True),
    "ablation1": (False, True),  # no flows
    "ablation2": (True, False),  # no MHGAT
    "masac": (False, False),
}


def parse_env_set(items) -> dict:
    """['key=value', ...] -> {key: value}; a ValueError names an item without '='."""
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"env_set item {item!r} must look like KEY=VALUE")
        out[key] = yaml.safe_load(value)
    return out


@dataclasses.dataclass(frozen=True)
class SACConfig:
    """NGASAC and its variants; the algorithm name sets the two switches."""

    algo: Algo = "ngasac"
    """ngasac | ablation1 (no flows) | ablation2 (no MHGAT) | masac (neither)"""
    scenario: str = "S0"
    """scenario name S0-S5 or a .yaml/.json map file"""
    evader: str = "evasive"
    """evader strategy: random or evasive"""
    env_set: tuple[str, ...] = ()
    """KEY=VALUE changes to the scenario's EnvParams, e.g. approach_reward=difference"""
    steps: int = 500_000
    """environment steps (one gradient update per step once a batch is stored)"""
    buffer_size: int = 500_000
    batch_size: int = 256
    tau: float = 0.01
    gamma: float = 0.95
    lr_actor: float = 1e-4
    lr_critic: float = 1e-3
    lr_alpha: float = 1e-3
    hidden: int = 64
    flows: int = 4
    """planar flow layers F when the variant has flows"""
    heads: int = 2
    """attention heads of MHGAT-O and of MHGAT-T"""
    gat_features: int = 8
    """output features per head (choice: 8 trains ~30% faster than 16 on XLA:CPU, see the README)"""
    dropout: float = 0.01
    init_alpha: float = 1.0
    """initial temperature (choice)"""
    normalize_obs: bool = True
    """running input normalisation (the paper's BN)"""
    lr_decay: bool = True
    """linear learning-rate decay to lr_final_fraction of each rate at the last step (schedule is a choice)"""
    lr_final_fraction: float = 0.1
    share_actor: bool = False
    """one actor for all searchers instead of one per searcher (Algorithm 1)"""
    eval_every: int = 10_000
    eval_episodes: int = 50

    @property
    def use_flows(self) -> bool:
        """Whether the actor has planar flows."""
        return VARIANTS[self.algo][0]

    @property
    def use_graph(self) -> bool:
        """Whether the critic is the MHGAT critic."""
        return VARIANTS[self.algo][1]

    def env_overrides(self) -> dict:
        """env_set as EnvParams keyword arguments (values parsed as YAML scalars)."""
        return parse_env_set(self.env_set)

    def validate(self) -> "SACConfig":
        """Raise a ValueError naming the first bad field."""
        if self.algo not in VARIANTS:
            raise ValueError(f"algo={self.algo!r} is unknown; valid: {', '.join(VARIANTS)}")
        for name in ("steps", "buffer_size", "batch_size", "hidden", "heads", "gat_features", "eval_every", "eval_episodes"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be > 0")
        self.env_overrides()
        if self.flows < 0:
            raise ValueError(f"flows={self.flows!r} must be >= 0")
        if self.batch_size > self.buffer_size:
            raise ValueError(f"batch_size={self.batch_size} must not exceed buffer_size={self.buffer_size}")
        for name in ("tau", "gamma", "dropout", "lr_final_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}={getattr(self, name)!r} must lie in [0, 1]")
        for name in ("lr_actor", "lr_critic", "lr_alpha", "init_alpha"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be > 0")
        return self
