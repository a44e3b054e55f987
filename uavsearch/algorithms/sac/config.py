"""The configuration of the SAC family; every default is Table 2 of the paper unless marked a choice."""

from __future__ import annotations

import dataclasses
from typing import ClassVar, Literal

from uavsearch.algorithms.common.config import OffPolicyConfig

Algo = Literal["ngasac", "ablation1", "ablation2", "masac"]
# the two switches behind the four names (§5.5, Table 5): planar flows in the actor, MHGAT in the critic
VARIANTS: dict[str, tuple[bool, bool]] = {
    "ngasac": (True, True),
    "ablation1": (False, True),  # no flows
    "ablation2": (True, False),  # no MHGAT
    "masac": (False, False),
}


@dataclasses.dataclass(frozen=True)
class SACConfig(OffPolicyConfig):
    """NGASAC and its variants (by default one gradient update per environment step once a batch is stored)."""

    POSITIVE: ClassVar[tuple[str, ...]] = (*OffPolicyConfig.POSITIVE, "heads", "gat_features", "lr_alpha", "init_alpha")
    NONNEGATIVE: ClassVar[tuple[str, ...]] = (*OffPolicyConfig.NONNEGATIVE, "flows", "anchor_weight")
    UNIT: ClassVar[tuple[str, ...]] = (*OffPolicyConfig.UNIT, "dropout")

    algo: Algo = "ngasac"
    """ngasac | ablation1 (no flows) | ablation2 (no MHGAT) | masac (neither)"""
    lr_alpha: float = 1e-3
    """learning rate of the entropy temperature alpha (Table 2)"""
    flows: int = 4
    """planar flow layers F when the variant has flows"""
    heads: int = 2
    """attention heads of MHGAT-O and of MHGAT-T"""
    gat_features: int = 8
    """output features per head (choice: 8 trains faster than 16 on XLA:CPU; docs/choices.md gives the measurement)"""
    dropout: float = 0.01
    """dropout rate in the critics (Table 2)"""
    set_critic: bool = False
    """the MHGAT critic reads the team as a set: eq. 38's MLP on each searcher's observation and action, then
    its outputs and the searchers' MHGAT features averaged over the searchers present (choice, for a family's
    worlds; off: the paper's joint input, slot by slot)"""
    init_alpha: float = 1.0
    """initial temperature (choice)"""
    anchor_weight: float = 0.0
    """a pull of the actors' deterministic actions towards their start's (the imitated actors with --imitation
    dagger), as TD3+BC's behaviour term (`common/anchor.py`): for SAC in units of the critics' mean |Q| (0.4 is
    TD3+BC's alpha of 2.5), for MAPPO beside its surrogate on standardised advantages; 0: none, the paper's
    actor loss (choice, beyond the paper)"""

    def errors(self) -> list[str]:
        """RunConfig's checks, and a set critic only where there is an MHGAT critic to read the team as a set."""
        out = super().errors()
        if self.set_critic and self.algo in VARIANTS and not self.use_graph:
            out.append(f"set_critic=True reads the MHGAT critic's team as a set, and algo={self.algo!r} has none "
                       "(its MLP critic is a set on a family's worlds already)")
        return out

    @property
    def use_flows(self) -> bool:
        """Whether the actor has planar flows."""
        return VARIANTS[self.algo][0]

    @property
    def use_graph(self) -> bool:
        """Whether the critic is the MHGAT critic."""
        return VARIANTS[self.algo][1]
