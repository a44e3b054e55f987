"""Static environment parameters (hashable, passed to jit as a static argument).

Every number here is either the paper's (Table 1, Table 2, §5.1) or a documented choice; the
choices table (docs/choices.md) lists each choice by its field name.
Obstacles are axis-aligned rectangles `(xmin, ymin, xmax, ymax)` in metres.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Annotated, Literal

from uavsearch.env.fieldcheck import Count, NonNegative, NonNegativeCount, Positive, Range, field_errors, from_text

Rect = tuple[float, float, float, float]


@dataclasses.dataclass(frozen=True)
class RandomObstacles:
    """Rectangles re-drawn at every reset (scenario S3)."""

    count: Count = 10
    side_min: Positive = 40.0  # m, §5.4
    side_max: Positive = 120.0  # m, §5.4
    min_gap: NonNegative = 30.0  # m between rectangles (choice: keeps every gap passable)
    start_clearance: NonNegative = 50.0  # m from every searcher start (choice)


def cells_per_side(size: float, cell_size: float) -> int:
    """Cells along each side of an area's coverage grid."""
    return int(round(size / cell_size))


@dataclasses.dataclass(frozen=True)
class EnvParams:
    """Everything that defines a scenario; frozen so that it can be a static jit argument."""

    # --- area, time (§5.1) ---
    size: Positive = 1000.0  # m, square area [0, size]^2
    dt: Positive = 1.0  # s (choice)
    max_steps: Count = 140  # T_max / dt, T_max = 140 s (§5.1)
    # --- searchers (§5.1, Table 1) ---
    starts: tuple[tuple[float, float], ...] = ((80.0, 80.0), (80.0, 100.0), (100.0, 80.0))
    start_heading: float = math.pi / 4  # rad (choice)
    start_speed: Positive = 10.0  # m/s (choice)
    speed_min: NonNegative = 9.0
    speed_max: Positive = 11.0
    accel_max: Positive = 1.0  # m/s^2
    turn_rate_max: Positive = math.pi / 3  # rad/s
    sensing_radius: Positive = 200.0  # R, m
    safe_distance: NonNegative = 1.0  # delta_s, m
    # --- radar (eq. 15) ---
    radar_rays: Count = 16  # choice
    radar_range: Positive = 100.0  # lambda_max, m
    radar_sees_boundary: bool = True  # choice
    warning_distance: NonNegative = 25.0  # delta_w, m
    # --- evader (§5.2, Table 1) ---
    evader: Literal["random", "evasive"] = "evasive"
    evader_speed: Positive = 12.0  # m/s
    evader_turn_max: NonNegative = math.pi / 3  # rad/s (choice)
    evader_random_turn: NonNegative = math.pi / 6  # rad per step, bound of the random turn (choice)
    evader_avoid_distance: NonNegative = 25.0  # m (§5.2)
    evader_spawn_margin: NonNegative = 25.0  # m from obstacles and boundary (choice)
    # --- task ---
    task: Literal["pursuit", "static_targets"] = "pursuit"  # S5 is static_targets
    n_targets: Count = 1
    monitor_steps: Count = 10  # T_s / dt, T_s = 10 s
    focus_timeout: Positive = 30.0  # s (choice)
    # --- obstacles ---
    obstacles: tuple[Rect, ...] = ()
    random_obstacles: RandomObstacles | None = None
    # --- coverage grid (choice) ---
    cell_size: Positive = 10.0  # m
    # a visit = a cell entering the field of view; saturates at 2**bits - 1. Nothing the package computes reads
    # the counts (reward, observation, metrics): 0 keeps none and steps faster (benchmarks/visit_counts.py)
    visit_count_bits: Annotated[int, Range(ge=0, le=16)] = 4
    area_unit: Literal["cell", "m2"] = "cell"
    # --- rewards ---
    # which reading pays the team: "aligned" (the default: terminal outcomes plus potential-based
    # shaping, fields shaping_* and *_reward below) or "paper" (eq. 16-25 with Table 2's constants,
    # c1-c5, r_success, r_fall, tracking_sign, approach_reward, area_unit); c6's warning is in both
    reward: Literal["paper", "aligned"] = "aligned"
    # --- the paper's reading (Table 2) ---
    c1: Positive = 1e4
    c2: Positive = 1.5e5
    c3: float = 100.0
    c4: float = 0.25
    c5: float = 1.2
    c6: NonNegative = 0.02
    r_success: float = 10.0
    r_fall: float = -10.0
    tracking_sign: Literal["per_agent", "team"] = "per_agent"  # choice for eq. 19 and 22
    # eq. 19/22 as written ("paper": +-C3/d at the new distance), or as a potential difference
    # ("difference": C3/d_new - C3/d_prev; "linear": C3/R (d_prev - d_new)/(v_max dt)); neither can be
    # farmed by a loop through beta (see docs/training.md)
    approach_reward: Literal["paper", "difference", "linear"] = "paper"
    # --- the aligned reading (choice; env/reward.py): r = outcome + warning + g Phi(s') - Phi(s), Phi = 0 once terminated ---
    success_reward: float = 100.0  # on success
    crash_reward: float = -100.0  # on a collision or departure
    timeout_reward: float = 0.0  # on truncation at max_steps
    # g of the potential difference: 1 (plain differences) trains far better than the learners' 0.95, whose
    # -(1 - g) Phi every step pushes them to end episodes (docs/training.md); 0.95 is Ng et al.'s exact form
    shaping_gamma: Annotated[float, Range(gt=0, le=1)] = 1.0
    shaping_explore: NonNegative = 100.0  # Phi += w * explored free area / free area (the paper's S_n / C1 in m^2)
    shaping_approach: NonNegative = 10.0  # Phi += w * sum_i (1 - min(d_i, size / 2) / (size / 2)), d_i to the estimate
    shaping_detect: NonNegative = 10.0  # Phi += w * detect_steps / monitor_steps
    shaping_cover: NonNegative = 0.0  # Phi += w * covered share of the suspected disc while focused
    # Phi(s') = 0 at a timeout too, so the potential is not kept by running out the clock (False: only on termination)
    shaping_zero_at_timeout: bool = False
    # --- action parameterisation (applied wherever unit actions become physical, training and evaluation) ---
    # "symmetric": a_v = u * accel_max (zero action = constant speed); "thrust": a_v = accel_max *
    # clip(1 + 2u, -1, 1) (zero action = full thrust, u = -1 full brake)
    accel_action: Literal["symmetric", "thrust"] = "thrust"
    # --- observation and critic ---
    # None = N - 1; more than N - 1 leaves the blocks past the team's teammates zeros (env/observation.py)
    observed_teammates: NonNegativeCount | None = None
    obstacle_neighbours: NonNegativeCount = 3  # K nearest obstacles per searcher for MHGAT-O
    privileged_critic: bool = False
    # observation extras beyond §4.2.3 (each appends named features to the observation and the global
    # state); the first three are on by default (docs/training.md), all False is the paper's observation
    obs_time: bool = True  # t / max_steps
    obs_detection: bool = True  # detect_steps / monitor_steps, the progress towards success
    obs_since_loss: bool = True  # steps since the evader was last seen / max_steps (0 before the first detection)
    obs_evader_heading: bool = False  # beyond the paper's observation: the evader's heading (sin, cos) while tracked
    # beyond the paper's observation: a block for each of the K nearest obstacles after the extras (`OBSTACLE`), the
    # entity actor's obstacle tokens; 0 = none (obstacles reach the actors through the radar only)
    obs_obstacles: NonNegativeCount = 0

    @property
    def n_agents(self) -> int:
        """Number of searchers."""
        return len(self.starts)

    @property
    def n_obstacles(self) -> int:
        """Number of obstacle rectangles (fixed or random)."""
        if self.random_obstacles is not None:
            return self.random_obstacles.count
        return len(self.obstacles)

    @property
    def n_teammates(self) -> int:
        """Number of teammates in each observation."""
        if self.observed_teammates is None:
            return self.n_agents - 1
        return self.observed_teammates

    @property
    def grid_cells(self) -> int:
        """Cells along each side of the coverage grid."""
        return cells_per_side(self.size, self.cell_size)

    @property
    def area_per_cell(self) -> float:
        """Area units per grid cell: 1 when areas are counted in cells, cell_size^2 in m^2."""
        return 1.0 if self.area_unit == "cell" else self.cell_size**2

    @property
    def focus_steps(self) -> int:
        """Steps of focused search before falling back to search."""
        return int(round(self.focus_timeout / self.dt))

    def replace(self, **changes) -> "EnvParams":
        """Return a copy with some fields changed (validated)."""
        return validate(dataclasses.replace(self, **changes))


# what a trained policy's inputs and outputs depend on: evaluation elsewhere keeps them as trained
POLICY_INTERFACE = ("obs_time", "obs_detection", "obs_since_loss", "obs_evader_heading", "obs_obstacles", "accel_action")


# fields that only one value of a setting reads: (setting, value) -> fields (an override of one of them
# under another value changes nothing, see `unread`)
READ_ONLY_UNDER = {
    ("reward", "paper"): ("c1", "c2", "c3", "c4", "c5", "r_success", "r_fall", "tracking_sign", "approach_reward",
                          "area_unit"),
    ("reward", "aligned"): ("success_reward", "crash_reward", "timeout_reward", "shaping_gamma", "shaping_explore",
                            "shaping_approach", "shaping_detect", "shaping_cover", "shaping_zero_at_timeout"),
}  # fmt: skip


def unread(p: EnvParams, names) -> list[str]:
    """'KEY only matters under SETTING=VALUE (here SETTING=OTHER)' for each of `names` that `p` does not read."""
    out = []
    for (setting, value), fields in READ_ONLY_UNDER.items():
        here = getattr(p, setting)
        out += [f"{k} only matters under {setting}={value} (here {setting}={here}): it changes nothing"
                for k in names if k in fields and here != value]  # fmt: skip
    return out


def policy_interface(p: EnvParams) -> dict:
    """The fields of `POLICY_INTERFACE` of a parameter set."""
    return {name: getattr(p, name) for name in POLICY_INTERFACE}


def square(cx: float, cy: float, side: float) -> Rect:
    """An axis-aligned square obstacle from its centre and side."""
    h = side / 2
    return (cx - h, cy - h, cx + h, cy + h)


def _rects_overlap(a: Rect, b: Rect, gap: float = 0.0) -> bool:
    """True when two rectangles overlap or come closer than `gap`."""
    return not (
        a[2] + gap <= b[0] or b[2] + gap <= a[0] or a[3] + gap <= b[1] or b[3] + gap <= a[1]
    )


def _point_in_rect(p: tuple[float, float], r: Rect, margin: float = 0.0) -> bool:
    """True when p lies inside the rectangle grown by margin (closed)."""
    return r[0] - margin <= p[0] <= r[2] + margin and r[1] - margin <= p[1] <= r[3] + margin


def validate(p: EnvParams) -> EnvParams:
    """Check a parameter set; raise ValueError naming the key and value when it is invalid.

    Each field's own range is its declaration (`fieldcheck`); what spans fields is checked here.
    """
    errors = field_errors(p)
    if errors:
        raise ValueError("; ".join(errors))
    if not p.speed_min < p.speed_max:
        raise ValueError(f"speed_min={p.speed_min!r} must be < speed_max={p.speed_max!r}")
    if not p.speed_min <= p.start_speed <= p.speed_max:
        raise ValueError(f"start_speed={p.start_speed!r} must lie in [speed_min, speed_max] = [{p.speed_min}, {p.speed_max}]")
    if p.n_agents < 1:
        raise ValueError(f"starts={p.starts!r} must name at least one searcher")
    if p.task == "pursuit" and p.n_targets != 1:
        raise ValueError(f"n_targets={p.n_targets!r} must be 1 for task 'pursuit'")
    ro = p.random_obstacles
    if ro is not None and ro.side_min > ro.side_max:
        raise ValueError(f"random_obstacles.side_min={ro.side_min!r} must not exceed random_obstacles.side_max={ro.side_max!r}")
    if abs(p.grid_cells * p.cell_size - p.size) > 1e-6:
        raise ValueError(f"cell_size={p.cell_size!r} must divide size={p.size!r}")
    for i, s in enumerate(p.starts):
        if not (0 <= s[0] <= p.size and 0 <= s[1] <= p.size):
            raise ValueError(f"starts[{i}]={s!r} lies outside the area [0, {p.size}]^2")
    for i, r in enumerate(p.obstacles):
        if not (r[0] < r[2] and r[1] < r[3]):
            raise ValueError(f"obstacles[{i}]={r!r} must have xmin < xmax and ymin < ymax")
        if not (0 <= r[0] and r[2] <= p.size and 0 <= r[1] and r[3] <= p.size):
            raise ValueError(f"obstacles[{i}]={r!r} lies outside the area [0, {p.size}]^2")
        for j, q in enumerate(p.obstacles[:i]):
            if _rects_overlap(r, q):
                raise ValueError(f"obstacles[{i}]={r!r} overlaps obstacles[{j}]={q!r}")
        for k, s in enumerate(p.starts):
            if _point_in_rect(s, r):
                raise ValueError(f"starts[{k}]={s!r} lies inside obstacles[{i}]={r!r}")
    return p


def parse_overrides(items, cls=None, what: str = "env_set") -> dict:
    """['key=value', ...] -> keyword arguments of dataclass `cls` (EnvParams unless given), each value
    read as its field's declared type.

    A ValueError names `what` and the item: a missing '=', an unknown field (with the valid ones), or
    a value that its type does not accept (`c2=1e30` is a float, `reward=papr` is refused with the choices).
    """
    cls = cls or EnvParams
    hints = {k: v for k, v in typing.get_type_hints(cls, include_extras=True).items()
             if typing.get_origin(v) is not typing.ClassVar}  # fmt: skip
    out = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{what} item {item!r} must look like KEY=VALUE")
        if key not in hints:
            raise ValueError(f"{what} item {item!r}: {key!r} is not an {cls.__name__} field; valid: {', '.join(hints)}")
        try:
            out[key] = from_text(key, text, hints[key])
        except ValueError as e:
            raise ValueError(f"{what} {e}") from None
    return out
