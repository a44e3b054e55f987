"""The paper's scenarios S0-S5 (§5.1, §5.4, Table 4) as named presets; one registry for all.

`uavsearch.env.make` builds parameters from a preset or a map file.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from uavsearch.env.params import EnvParams, RandomObstacles, Rect, _rects_overlap, square, validate

SIDE = 70.0  # m, the paper's square obstacles (§5.1)
S0_CENTRES = (
    (250, 250), (520, 180), (780, 300), (180, 520), (450, 470),
    (720, 560), (300, 780), (560, 720), (820, 820), (880, 120),
)  # fmt: skip


def s0_obstacles() -> tuple[Rect, ...]:
    """The ten fixed 70 m squares of S0 (layout is a choice; the paper shows only a figure)."""
    return tuple(square(float(x), float(y), SIDE) for x, y in S0_CENTRES)


def seeded_squares(base: tuple[Rect, ...], total: int, seed: int, starts, gap: float = 30.0):
    """Add squares drawn with a fixed numpy seed to `base` until there are `total` (for S2)."""
    rng = np.random.default_rng(seed)
    rects = list(base)
    while len(rects) < total:
        cx, cy = rng.uniform(SIDE / 2 + gap, 1000.0 - SIDE / 2 - gap, size=2)
        r = square(float(round(cx)), float(round(cy)), SIDE)
        near_start = any(
            r[0] - 50 <= s[0] <= r[2] + 50 and r[1] - 50 <= s[1] <= r[3] + 50 for s in starts
        )
        if not near_start and not any(_rects_overlap(r, q, gap) for q in rects):
            rects.append(r)
    return tuple(rects)


def s0(evader: str = "evasive") -> EnvParams:
    """S0: the baseline of §5.1."""
    return validate(EnvParams(evader=evader, obstacles=s0_obstacles()))


def s1(evader: str = "evasive") -> EnvParams:
    """S1: dispersed fixed starts."""
    return s0(evader).replace(starts=((100.0, 100.0), (500.0, 100.0), (100.0, 500.0)))


def s2(evader: str = "evasive") -> EnvParams:
    """S2: high density, 20 fixed squares (S0's ten plus ten from a fixed seed)."""
    base = s0(evader)
    return base.replace(obstacles=seeded_squares(base.obstacles, 20, seed=2, starts=base.starts))


def s3(evader: str = "evasive") -> EnvParams:
    """S3: ten random-size rectangles re-drawn every episode."""
    return s0(evader).replace(obstacles=(), random_obstacles=RandomObstacles())


def s4(evader: str = "evasive") -> EnvParams:
    """S4: four searchers."""
    starts = ((80.0, 80.0), (80.0, 100.0), (100.0, 80.0), (100.0, 100.0))
    return s0(evader).replace(starts=starts)


def s5(evader: str = "evasive") -> EnvParams:
    """S5: new task, three static targets; success when all are found."""
    return s0(evader).replace(task="static_targets", n_targets=3)


SCENARIOS: dict[str, Callable[[str], EnvParams]] = {
    "S0": s0, "S1": s1, "S2": s2, "S3": s3, "S4": s4, "S5": s5,
}  # fmt: skip
EVADERS = ("random", "evasive")
