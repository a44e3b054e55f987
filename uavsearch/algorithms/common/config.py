"""What every algorithm's config shares: the task, the budget, the evaluation, and the checks.

Each algorithm's frozen dataclass extends `RunConfig` (or `OffPolicyConfig`); tyro turns the fields (with these
docstrings) into `uavsearch train` options.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import ClassVar, Literal

from uavsearch.algorithms.common.compat import CONFIG_GENERATION


def parse_env_set(items) -> dict:
    """['key=value', ...] -> EnvParams keyword arguments, typed by the fields (`params.parse_overrides`)."""
    from uavsearch.env.params import parse_overrides

    return parse_overrides(items)


def _rule_errors(config, names, test, rule: str) -> list[str]:
    """'name=value must ...' for every field among `names` whose value fails `test`."""
    return [f"{n}={getattr(config, n)!r} must {rule}" for n in names if not test(getattr(config, n))]


@dataclasses.dataclass(frozen=True)
class RunConfig:
    """Fields of every trainer; the subclass sets `algo` (a Literal of its names) and adds its own.

    `validate()` is the one check of every config: it names every bad field with its value. A
    subclass lists its fields under the rules below (`POSITIVE`, `NONNEGATIVE`, `UNIT`) and adds
    checks that span several fields in `errors()`.
    """

    POSITIVE: ClassVar[tuple[str, ...]] = ("steps", "hidden", "eval_every", "eval_episodes", "imitation_rounds",
                                           "imitation_steps", "imitation_updates", "imitation_std", "world_pool")  # fmt: skip
    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("actor_warmup",)
    UNIT: ClassVar[tuple[str, ...]] = ("gamma", "lr_final_fraction")  # in [0, 1]

    algo: str = ""
    scenario: str = "S0"
    """scenario name S0-S5, a .yaml/.json map file, or family:train (each episode in a world drawn from the family's
    training split)"""
    evader: str | None = None
    """evader strategy: random or evasive; None keeps the scenario's own (evasive for S0-S5)"""
    env_set: tuple[str, ...] = ()
    """KEY=VALUE changes to the scenario's EnvParams, e.g. approach_reward=linear"""
    steps: int = 500_000
    """environment steps"""
    gamma: float = 0.95
    """discount factor of the returns (Table 2)"""
    hidden: int = 64
    """units in each hidden layer of the actors and critics (Table 2)"""
    normalize_obs: bool = True
    """running input normalisation (the paper's BN)"""
    lr_decay: bool = True
    """linear learning-rate decay to lr_final_fraction of each rate at the last update (schedule is a choice)"""
    lr_final_fraction: float = 0.1
    """with lr_decay, the fraction of each learning rate left at the last update"""
    share_actor: bool = False
    """one actor for all searchers instead of one per searcher (Algorithm 1)"""
    actor: Literal["mlp", "entity"] = "mlp"
    """mlp | entity: the actor's torso; entity reads its own and each teammate's features as tokens, with one set of
    weights for every searcher and any team size (networks/entity.py; it reads the observation unnormalised)"""
    world_pool: int = 1024
    """with scenario family:train, the training worlds drawn at the start; each episode flies one of them at random"""
    world_sampling: Literal["uniform", "learnability"] = "uniform"
    """uniform | learnability: with scenario family:train, how an episode's world is drawn from the pool: uniformly,
    or weighted by p (1 - p) of each world's recent success p (a moving average over its episodes)"""
    evader_speed_curriculum: bool = False
    """the evader's speed in training rises linearly from 0.8 to 1.2 times each world's own over the run's steps
    (the run loop's evaluations, and every evaluation after, fly the world's own speed)"""
    eval_every: int = 10_000
    """environment steps between evaluations (each one can become best or a top checkpoint)"""
    eval_episodes: int = 50
    """episodes of each evaluation during training"""
    imitation: Literal["none", "dagger"] = "none"
    """none | dagger: initialise the actors by imitating the heuristic planner before training (beyond the paper)"""
    imitation_rounds: int = 8
    """DAgger rounds: the first rolls out the heuristic, each later one the actors trained so far"""
    imitation_steps: int = 40_000
    """environment steps collected per round, every one labelled with the heuristic's action"""
    imitation_updates: int = 4_000
    """minibatch updates per round, on the labels of all rounds so far"""
    imitation_std: float = 0.3
    """the pre-squash standard deviation the imitated actors start with (actors that have one)"""
    actor_warmup: int = 0
    """environment steps at the start without actor updates: the critics first learn the initial actors' values"""
    config_generation: int = CONFIG_GENERATION
    """the generation of defaults the run was made under (a saved config without it reads as 1, see compat.read_saved)"""

    def __post_init__(self):
        """env_set as a tuple however it was given (JSON gives a list): configs stay hashable."""
        object.__setattr__(self, "env_set", tuple(self.env_set))

    def env_overrides(self) -> dict:
        """env_set as EnvParams keyword arguments."""
        return parse_env_set(self.env_set)

    def family(self):
        """(Family, split) of a family scenario (family:train), None for one world (`env.worlds.parse`)."""
        from uavsearch.env.worlds import parse

        return parse(self.scenario)

    def make_env_params(self):
        """The environment this config trains in: its scenario and evader with the env_set changes (for a family,
        the rules every world of it shares, `Family.base`: an entity actor observes every teammate of the six
        slots, a fixed-slot one the two nearest, as on S0)."""
        from uavsearch.algorithms.common.team import flies_any_team
        from uavsearch.env.make import make

        family = self.family()
        if family is not None:  # a fixed-slot actor observes S0's two teammates, so it flies any team of 3-6
            base = family[0].base()
            base = base if flies_any_team(self) else base.replace(observed_teammates=2)
            return base.replace(**self.env_overrides()) if self.env_set else base
        return make(self.scenario, self.evader, **self.env_overrides())

    def without_world(self):
        """The config with its world (scenario, evader, env_set) at the defaults: what a trainer's programs
        are built from, beside the spec of the world (`trainer.over_spec`). A family scenario stays: drawing
        its worlds is part of the programs."""
        return dataclasses.replace(self, scenario=self.scenario if self.family() else "S0", evader=None, env_set=())

    def family_errors(self) -> list[str]:
        """What keeps this config from training on its family scenario ([] for one world)."""
        try:
            family = self.family()
        except ValueError as e:
            return [str(e)]
        if family is None:
            if self.world_sampling != "uniform":
                return [f"world_sampling={self.world_sampling!r} draws a family's worlds: it needs scenario family:train"]
            return []
        if family[1] != "train":
            return [f"scenario={self.scenario!r} is the family's held-out split: training draws family:train only"]
        out = []
        if self.evader is not None:
            out.append(f"evader={self.evader!r}: a family draws the evader of each world; leave --evader out")
        return out

    def errors(self) -> list[str]:
        """Every bad field with its value ([] when the config is valid)."""
        out = []
        for name, hint in typing.get_type_hints(type(self)).items():  # algo and every other choice
            choices = typing.get_args(hint) if typing.get_origin(hint) is Literal else None
            if choices and getattr(self, name) not in choices:
                out.append(f"{name}={getattr(self, name)!r} is unknown; valid: {', '.join(choices)}")
        numbers = [n for n, h in typing.get_type_hints(type(self)).items() if h in (int, float, int | None, float | None)]
        out += _rule_errors(self, numbers, lambda v: v is None or math.isfinite(v), "be a finite number")
        out += _rule_errors(self, self.POSITIVE, lambda v: v > 0, "be > 0")
        out += _rule_errors(self, self.NONNEGATIVE, lambda v: v >= 0, "be >= 0")
        out += _rule_errors(self, self.UNIT, lambda v: 0.0 <= v <= 1.0, "lie in [0, 1]")
        family = self.family_errors()
        out += family
        try:  # the scenario with the env_set changes, each value in its field's range
            if not family:
                self.make_env_params()
        except ValueError as e:
            out.append(str(e))
        return out

    def validate(self):
        """The config itself, or a ValueError naming every bad field with its value."""
        errors = self.errors()
        if errors:
            raise ValueError("; ".join(errors))
        return self


@dataclasses.dataclass(frozen=True)
class OffPolicyConfig(RunConfig):
    """Fields of the trainers on the shared off-policy loop (the SAC family, MADDPG): Table 2's values."""

    POSITIVE: ClassVar[tuple[str, ...]] = (*RunConfig.POSITIVE, "buffer_size", "batch_size", "lr_actor", "lr_critic",
                                           "num_envs", "updates_per_step")  # fmt: skip
    UNIT: ClassVar[tuple[str, ...]] = (*RunConfig.UNIT, "tau")

    buffer_size: int = 500_000
    """replay capacity in transitions (Table 2)"""
    batch_size: int = 256
    """transitions per gradient update (Table 2)"""
    tau: float = 0.01
    """Polyak rate of the target networks (Table 2)"""
    lr_actor: float = 1e-4
    """actor learning rate"""
    lr_critic: float = 1e-3
    """critic learning rate"""
    num_envs: int = 1
    """environments stepped together in each collection step (vmapped); steps and eval_every count transitions"""
    updates_per_step: int = 1
    """gradient updates after each collection step once a batch is stored (per transition: updates_per_step / num_envs)"""

    @property
    def gradient_updates(self) -> int:
        """Gradient updates of a whole run: every collection step from the one that stores a full batch on."""
        first = math.ceil(self.batch_size / self.num_envs)  # the collection step that fills the first batch
        return max(self.steps // self.num_envs - first + 1, 0) * self.updates_per_step

    def errors(self) -> list[str]:
        """RunConfig's checks, a batch that fits the buffer, and a budget and evaluation period in whole
        collection steps."""
        out = super().errors()
        if self.batch_size > self.buffer_size:
            out.append(f"batch_size={self.batch_size!r} must not exceed buffer_size={self.buffer_size!r}")
        if self.num_envs > 0:
            for name in ("steps", "eval_every"):
                if getattr(self, name) % self.num_envs:
                    out.append(f"{name}={getattr(self, name)!r} must be a multiple of num_envs={self.num_envs!r}")
            if self.num_envs > self.buffer_size:
                out.append(f"num_envs={self.num_envs!r} must not exceed buffer_size={self.buffer_size!r}")
        return out
