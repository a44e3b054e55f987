"""What every algorithm's config shares: the task, the budget, the evaluation, and the checks.

Each algorithm's frozen dataclass extends `RunConfig` (or `OffPolicyConfig`); tyro turns the fields (with these
docstrings) into `uavsearch train` options.
"""

from __future__ import annotations

import dataclasses


def parse_env_set(items) -> dict:
    """['key=value', ...] -> {key: value} with values read as YAML scalars; a ValueError names a bad item."""
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"env_set item {item!r} must look like KEY=VALUE")
        out[key] = yaml.safe_load(value)
    return out


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Fields of every trainer; the subclass sets `algo` and adds its own."""

    algo: str = ""
    scenario: str = "S0"
    """scenario name S0-S5 or a .yaml/.json map file"""
    evader: str = "evasive"
    """evader strategy: random or evasive"""
    env_set: tuple[str, ...] = ()
    """KEY=VALUE changes to the scenario's EnvParams, e.g. approach_reward=linear"""
    steps: int = 500_000
    """environment steps"""
    gamma: float = 0.95
    hidden: int = 64
    normalize_obs: bool = True
    """running input normalisation (the paper's BN)"""
    lr_decay: bool = True
    """linear learning-rate decay to lr_final_fraction of each rate at the last update (schedule is a choice)"""
    lr_final_fraction: float = 0.1
    share_actor: bool = False
    """one actor for all searchers instead of one per searcher (Algorithm 1)"""
    eval_every: int = 10_000
    eval_episodes: int = 50

    def env_overrides(self) -> dict:
        """env_set as EnvParams keyword arguments."""
        return parse_env_set(self.env_set)

    def check(self, algos, positive=(), unit=(), rates=()):
        """Raise a ValueError naming the first bad field; `unit` fields lie in [0, 1], `rates` are > 0."""
        if self.algo not in algos:
            raise ValueError(f"algo={self.algo!r} is unknown; valid: {', '.join(algos)}")
        for name in ("steps", "hidden", "eval_every", "eval_episodes", *positive):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be > 0")
        self.env_overrides()
        for name in ("gamma", "lr_final_fraction", *unit):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}={getattr(self, name)!r} must lie in [0, 1]")
        for name in rates:
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be > 0")
        return self


@dataclasses.dataclass(frozen=True)
class OffPolicyConfig(RunConfig):
    """Fields of the trainers on the shared off-policy loop (the SAC family, MADDPG): Table 2's values."""

    buffer_size: int = 500_000
    batch_size: int = 256
    tau: float = 0.01
    lr_actor: float = 1e-4
    lr_critic: float = 1e-3

    def check(self, algos, positive=(), unit=(), rates=()):
        """RunConfig's checks with the replay, target and rate fields, and a batch that fits the buffer."""
        super().check(algos, ("buffer_size", "batch_size", *positive), ("tau", *unit), ("lr_actor", "lr_critic", *rates))
        if self.batch_size > self.buffer_size:
            raise ValueError(f"batch_size={self.batch_size} must not exceed buffer_size={self.buffer_size}")
        return self
