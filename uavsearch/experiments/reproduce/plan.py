"""The experiment plan of `uavsearch reproduce`: which training cells each of the paper's tables needs.

A cell is one training run (algorithm × evader × seed on S0, under the default reward reading or,
for one NGASAC column per evader, the paper's; for Table 4 also NGASAC × seed on the family's training
split, whose worlds bring either evader, once with the paper's critic and once with the set critic).
Its run directory is `<runs>/<cell name>`; the runner reuses a finished run and resumes an unfinished
one (`runner.train_unless_finished`), so rerunning a plan after an interruption repeats no finished
work. Evaluations of a cell go to `<out>/raw/<cell name>.json`.
"""

from __future__ import annotations

import dataclasses

TABLES = ("table3", "table4", "table5")
EVADERS = ("random", "evasive")
TABLE3_ALGOS = ("ngasac", "masac", "mappo", "maddpg")
TABLE5_ALGOS = ("ngasac", "ablation1", "ablation2", "masac")
TABLE4_SCENARIOS = ("S0", "S1", "S2", "S3", "S4", "S5")
FAMILY = "family:train"
MIXED = "mixed"  # a family cell's evader: each of its worlds brings its own
# a family cell's settings beyond the defaults: the entity actor flies any team (S4's four searchers, the
# family's two to six), and four environments per step with two updates each take half the updates per
# transition of the default one and one, so a step costs about half as much where the updates dominate
FAMILY_FIELDS = {"actor": "entity", "num_envs": 4, "updates_per_step": 2}
CRITICS = ("joint", "set")  # a cell's critic: the paper's (eq. 38 on the joint input) or `--set-critic`'s

# --quick: the whole pipeline at the trainers' tiny size (`registry.TINY_FIELDS`) on a tiny budget
QUICK_BUDGET = {"mappo": (800, 400)}  # algo -> (steps, eval_every); the others (216, 108)


@dataclasses.dataclass(frozen=True, order=True)
class Cell:
    """One training run of the plan."""

    algo: str
    evader: str
    seed: int
    reading: str = "default"
    """the reward reading it trains under: the default, or the paper's as written (`reward=paper`)"""
    world: str = "S0"
    """where it trains: S0, or the family's training split (FAMILY, its evader then MIXED)"""
    critic: str = "joint"
    """the critic's input: the paper's joint one, or the team as a set (`--set-critic`: family cells)"""

    def __post_init__(self):
        if self.critic not in CRITICS:
            raise ValueError(f"critic={self.critic!r} is unknown; valid: {', '.join(CRITICS)}")

    @property
    def family(self) -> bool:
        """Whether it trains on the family of worlds."""
        return self.world == FAMILY

    @property
    def name(self) -> str:
        """Its run directory's and raw file's name."""
        where = "family" if self.family else self.evader
        where += "" if self.critic == "joint" else f"_{self.critic}"
        return f"{self.algo}_{where}_s{self.seed}" + ("" if self.reading == "default" else f"_{self.reading}")

    def identity(self) -> dict:
        """The cell as its raw records name it: an S0 cell without `world` and a joint-critic cell without
        `critic`, as every record made before those fields had it, so that those records still stand for
        their cells."""
        fields = dataclasses.asdict(self)
        if not self.family:
            del fields["world"]
        if self.critic == "joint":
            del fields["critic"]
        return fields

    @property
    def eval_evader(self) -> str:
        """The evader its reported episodes fly against: its own, or a family cell's Table 4 one (evasive)."""
        return "evasive" if self.family else self.evader

    @property
    def in_table4(self) -> bool:
        """Whether Table 4 evaluates it on S0-S5: the evasive-trained and the family-trained NGASAC."""
        return (self.algo, self.reading) == ("ngasac", "default") and self.evader in ("evasive", MIXED)

    def config(self, steps: int, quick: bool = False):
        """The algorithm's validated config of this cell (`quick`: the tiny budget, `steps` ignored)."""
        from uavsearch.algorithms.registry import make_config, tiny_fields

        fields = {"scenario": self.world, "evader": None if self.family else self.evader, "steps": steps}
        if self.family:
            fields.update(FAMILY_FIELDS)
        if self.critic == "set":
            fields["set_critic"] = True
        if self.reading != "default":
            fields["env_set"] = (f"reward={self.reading}",)
        if quick:
            fields.update(tiny_fields(self.algo))
            fields["steps"], fields["eval_every"] = QUICK_BUDGET.get(self.algo, (216, 108))
        return make_config(self.algo, **fields)


@dataclasses.dataclass(frozen=True)
class SeedGroup:
    """Cells that differ only by seed: what `--seeds-together` trains in one vmapped program."""

    cells: tuple[Cell, ...]

    @property
    def name(self) -> str:
        """e.g. mappo_evasive_s0-2 (its first cell's name, the seeds as a range; a group of one: the cell's name)."""
        first, last = self.cells[0], self.cells[-1]
        return first.name if first is last else first.name.replace(f"_s{first.seed}", f"_s{first.seed}-{last.seed}", 1)


def seed_groups(chosen: list[Cell]) -> list[SeedGroup]:
    """`chosen` grouped by everything but the seed, each group's seeds in order, groups in plan order."""
    groups: dict[tuple, list[Cell]] = {}
    for c in sorted(chosen):
        groups.setdefault((c.algo, c.evader, c.reading, c.world, c.critic), []).append(c)
    return [SeedGroup(tuple(g)) for g in groups.values()]


def cells(which: str, seeds: int, algos: tuple[str, ...] = (), names: tuple[str, ...] = ()) -> list[Cell]:
    """The cells `which` (a table or all) needs, seeds 0..seeds-1, sorted and without repeats;
    only those of `algos` if any are named, and only those called `names` if any are named."""
    if which not in (*TABLES, "all"):
        raise ValueError(f"which={which!r} is unknown; valid: {', '.join((*TABLES, 'all'))}")
    if seeds <= 0:
        raise ValueError(f"seeds={seeds!r} must be > 0")
    known = sorted({*TABLE3_ALGOS, *TABLE5_ALGOS})
    for a in algos:
        if a not in known:
            raise ValueError(f"algos item {a!r} is unknown; valid: {', '.join(known)}")
    wanted = TABLES if which == "all" else (which,)
    out: set[Cell] = set()
    for table in wanted:
        if table == "table3":
            out |= {Cell(a, e, s) for a in TABLE3_ALGOS for e in EVADERS for s in range(seeds)}
            out |= {Cell("ngasac", e, 0, "paper") for e in EVADERS}  # the paper's reading, one column of its own
        if table == "table4":
            out |= {Cell("ngasac", "evasive", s) for s in range(seeds)}
            out |= {Cell("ngasac", MIXED, s, world=FAMILY, critic=c) for c in CRITICS for s in range(seeds)}
        if table == "table5":
            out |= {Cell(a, "evasive", s) for a in TABLE5_ALGOS for s in range(seeds)}
    chosen = sorted(c for c in out if not algos or c.algo in algos)
    planned = {c.name for c in chosen}
    for n in names:
        if n not in planned:
            valid = ", ".join(sorted(planned))
            raise ValueError(f"cells item {n!r} is not in the plan of which={which!r}, seeds={seeds}; valid: {valid}")
    return [c for c in chosen if not names or c.name in names]
