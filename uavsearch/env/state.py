"""The environment state (a pytree) and the phase codes.

Shape legend: N searchers, T targets (1 evader, or 3 static targets in S5), M obstacles,
G grid rows, W words per row, B visit-count planes, R radar rays.
"""

from __future__ import annotations

from typing import NamedTuple

import jax

SEARCH, TRACK, FOCUSED = 0, 1, 2
PHASE_NAMES = ("search", "track", "focused")


class EnvState(NamedTuple):
    """Everything that changes during an episode; parameters live in EnvParams."""

    pos: jax.Array  # [N, 2] m
    heading: jax.Array  # [N] rad
    speed: jax.Array  # [N] m/s
    radar: jax.Array  # [N, R] lambda in metres, of the current positions
    target_pos: jax.Array  # [T, 2] m (the evader, or S5's static targets)
    target_heading: jax.Array  # [T] rad
    found: jax.Array  # [T] bool, S5: seen at least once
    obstacles: jax.Array  # [M, 4]
    free: jax.Array  # [W, G] uint32, cells not inside obstacles
    explored: jax.Array  # [W, G] uint32, cells ever inside a sensing disc
    in_view: jax.Array  # [W, G] uint32, free cells inside some sensing disc now
    visits: tuple  # B arrays [W, G] uint32: bit-sliced saturating counts of entries into view (none for B = 0)
    covered_since_loss: jax.Array  # [W, G] uint32, cells seen since the last loss
    union_area: jax.Array  # [] S_c of this step, in area units
    suspected_area: jax.Array  # [] S_s of this step, in area units
    phase: jax.Array  # [] int32, SEARCH / TRACK / FOCUSED
    seen: jax.Array  # [] bool, evader inside some sensing disc now
    last_known: jax.Array  # [2] beta, the evader's position when last seen
    lost_steps: jax.Array  # [] int32, steps since the evader was last seen (0 while seen)
    detect_steps: jax.Array  # [] int32, consecutive steps with the evader seen
    t: jax.Array  # [] int32 steps taken
    first_seen: jax.Array  # [] int32 step of first detection, -1 if never
    lost_total: jax.Array  # [] int32 steps unseen after the first detection
    losses: jax.Array  # [] int32 number of times the evader was lost
    ret: jax.Array  # [] float32 return so far
