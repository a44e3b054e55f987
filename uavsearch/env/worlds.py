"""A procedural family of worlds, each drawn in JAX from a seed, with a fixed held-out split.

A world of the family: 0-25 rectangular obstacles with sides of 40-120 m (S0's and S2's 70 m squares and
S3's random rectangles lie inside that range), a team of 2-6 searchers starting clustered (as in S0),
dispersed (as in S1) or anywhere clear in one quadrant, the random or the evasive evader. The whole
layout is then mirrored onto one of the four corners. Every draw is valid: obstacles lie inside the area,
apart by `min_gap`, clear of every start by `start_clearance`, and clear of a box in the opposite corner,
more than the sensing radius from every start, so that the evader always has somewhere to spawn unseen.

The split is by seed: world s is `draw(PRNGKey(s))`; `family:test` is the fixed list of the first
TEST_WORLDS seeds divisible by 10, and `family:train` draws only seeds that are not, so training can
never meet a test world. Both are addressable as scenarios by `evaluate` (`--scenario`, `--scenarios`).
Shape legend: N searcher slots (6), M obstacle slots (25).
"""

from __future__ import annotations

import dataclasses
from functools import partial

import jax
import jax.numpy as jnp

from uavsearch.env.geometry import inside_rects, length2
from uavsearch.env.obstacles import PARKED
from uavsearch.env.params import EnvParams
from uavsearch.env.world import PARKED_SEARCHER, Env, bind, spec_of

SPLITS = ("train", "test")
TEST_WORLDS = 100
PREFIXES = {"family": "pursuit", "family-static": "static_targets"}
LAYOUTS = ("clustered", "dispersed", "anywhere")
# searcher offsets of the dispersed layout, in units of its spread (S1's three are the first three)
DISPERSED = ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.5, 0.5), (1.0, 0.5), (0.5, 1.0))


@dataclasses.dataclass(frozen=True)
class Family:
    """The ranges a world of the family is drawn from (metres)."""

    task: str = "pursuit"
    team: tuple[int, int] = (2, 6)
    obstacles: tuple[int, int] = (0, 25)
    side: tuple[float, float] = (40.0, 120.0)
    min_gap: float = 30.0  # between obstacles, as in S3
    start_clearance: float = 50.0  # from every start, as in S3
    home: float = 560.0  # starts lie in [40, home]^2 before mirroring
    spawn_box: tuple[float, float] = (800.0, 960.0)  # kept clear of obstacles (both axes), opposite the starts
    tries: int = 200  # draws per obstacle before its slot stays empty

    def base(self) -> EnvParams:
        """The parameter set every world shares (S0's rules), with the most searchers and obstacle slots."""
        n = self.team[1]
        starts = tuple((80.0 + 20.0 * (i % 3), 80.0 + 20.0 * (i // 3)) for i in range(n))
        return EnvParams(starts=starts, task=self.task, n_targets=1 if self.task == "pursuit" else 3)

    def env(self, base: EnvParams | None = None) -> Env:
        """The family's base world in the spec of all its worlds (`base` adjusted for a policy, or its own)."""
        base = base or self.base()
        spec = dataclasses.replace(spec_of(base), n_obstacles=self.obstacles[1])
        return bind(base, spec)


def parse(name: str) -> tuple[Family, str] | None:
    """(family, split) of a name like 'family:test', None for any other name; a ValueError names a bad split."""
    prefix, sep, split = name.partition(":")
    if not sep or prefix not in PREFIXES:
        return None
    if split not in SPLITS:
        raise ValueError(f"scenario={name!r}: split {split!r} is unknown; valid: {', '.join(f'{prefix}:{s}' for s in SPLITS)}")
    return Family(task=PREFIXES[prefix]), split


def test_seeds() -> jax.Array:
    """[TEST_WORLDS] the seeds of the held-out worlds: 0, 10, 20, ..."""
    return 10 * jnp.arange(TEST_WORLDS, dtype=jnp.int32)


def train_seeds(key: jax.Array, n: int) -> jax.Array:
    """[n] seeds of training worlds: never divisible by 10, so never a test world's."""
    k_q, k_r = jax.random.split(key)
    q = jax.random.randint(k_q, (n,), 0, 2**27)
    return 10 * q + jax.random.randint(k_r, (n,), 1, 10)


def split_seeds(split: str, key: jax.Array, n: int) -> jax.Array:
    """[n] world seeds of a split for n episodes: fresh training draws, or the test list in turn."""
    if split == "train":
        return train_seeds(key, n)
    return test_seeds()[jnp.arange(n) % TEST_WORLDS]


def _starts(key: jax.Array, family: Family, n_slots: int) -> jax.Array:
    """[N, 2] starts in the home quadrant, in one of the three layouts."""
    k_layout, k_anchor, k_spread, k_any = jax.random.split(key, 4)
    layout = jax.random.randint(k_layout, (), 0, len(LAYOUTS))
    i = jnp.arange(n_slots)
    anchor = jax.random.uniform(k_anchor, (2,), minval=60.0, maxval=300.0)
    clustered = anchor + 20.0 * jnp.stack([i % 3, i // 3], -1)
    spread = jax.random.uniform(k_spread, (), minval=200.0, maxval=family.home - 100.0)
    dispersed = 80.0 + spread * jnp.asarray(DISPERSED[:n_slots])
    # anywhere: distinct cells of a 5 x 5 grid over the quadrant, jittered within each (>= 24 m apart)
    k_cells, k_jitter = jax.random.split(k_any)
    cell = (family.home - 40.0) / 5
    picked = jax.random.permutation(k_cells, 25)[:n_slots]
    centres = 40.0 + cell * (jnp.stack([picked % 5, picked // 5], -1) + 0.5)
    anywhere = centres + jax.random.uniform(k_jitter, (n_slots, 2), minval=-cell / 2 + 12.0, maxval=cell / 2 - 12.0)
    return jnp.select([layout == 0, layout == 1], [clustered, dispersed], anywhere)


def _obstacles(key: jax.Array, family: Family, starts: jax.Array, active: jax.Array, n_slots: int) -> jax.Array:
    """[M, 4] rectangles: `count` of them placed one by one, each clear of the others, the starts and the spawn box."""
    k_count, k_rects = jax.random.split(key)
    count = jax.random.randint(k_count, (), family.obstacles[0], family.obstacles[1] + 1)
    near = jnp.where(active[:, None], starts, jnp.asarray(PARKED_SEARCHER))
    box = jnp.array([family.spawn_box[0], family.spawn_box[0], family.spawn_box[1], family.spawn_box[1]])
    gap = family.min_gap

    def apart(rect, others, margin):
        """[K] whether `rect` keeps `margin` from each of the rectangles `others` [K, 4]."""
        return ((rect[2] + margin <= others[:, 0]) | (others[:, 2] + margin <= rect[0])
                | (rect[3] + margin <= others[:, 1]) | (others[:, 3] + margin <= rect[1]))  # fmt: skip

    def draw(k):
        k_side, k_pos = jax.random.split(k)
        side = jax.random.uniform(k_side, (2,), minval=family.side[0], maxval=family.side[1])
        lo = jax.random.uniform(k_pos, (2,), minval=0.0, maxval=1000.0 - side)
        return jnp.concatenate([lo, lo + side])

    def place(i, carry):
        k, placed = carry
        k, k_first = jax.random.split(k)

        def fits(rect):
            others = jnp.all(apart(rect, placed, gap) | (jnp.arange(n_slots) >= i))
            clear = ~jnp.any(inside_rects(near, rect[None], family.start_clearance))
            return others & clear & apart(rect, box[None], 0.0)[0]

        def retry(c):
            kk, _, tries = c
            kk, k_draw = jax.random.split(kk)
            return kk, draw(k_draw), tries + 1

        def more(c):
            return (i < count) & ~fits(c[1]) & (c[2] < family.tries)

        _, rect, tries = jax.lax.while_loop(more, retry, (k_first, draw(k_first), jnp.int32(0)))
        keep = (i < count) & fits(rect)
        return k, placed.at[i].set(jnp.where(keep, rect, jnp.asarray(PARKED, rect.dtype)))

    placed = jnp.tile(jnp.asarray(PARKED, jnp.float32), (n_slots, 1))
    return jax.lax.fori_loop(0, n_slots, place, (k_rects, placed))[1]


def _mirrored(starts, rects, valid, flip, size: float):
    """Starts and rectangles mirrored in x and/or y (flip [2] bool); parked slots stay parked."""
    sx = jnp.where(flip[0], size - starts[:, 0], starts[:, 0])
    sy = jnp.where(flip[1], size - starts[:, 1], starts[:, 1])
    x0 = jnp.where(flip[0], size - rects[:, 2], rects[:, 0])
    x1 = jnp.where(flip[0], size - rects[:, 0], rects[:, 2])
    y0 = jnp.where(flip[1], size - rects[:, 3], rects[:, 1])
    y1 = jnp.where(flip[1], size - rects[:, 1], rects[:, 3])
    mirrored = jnp.stack([x0, y0, x1, y1], -1)
    return jnp.stack([sx, sy], -1), jnp.where(valid[:, None], mirrored, rects)


def draw(seed: jax.Array, family: Family, base: Env) -> Env:
    """World `seed` of the family, in the spec and with the rules of `base` (`Family.env`)."""
    from uavsearch.env.core import fixed_layout_start

    n_slots, m_slots = base.n_agents, base.n_obstacles
    k_team, k_starts, k_rects, k_flip, k_evader = jax.random.split(jax.random.PRNGKey(seed), 5)
    team = jax.random.randint(k_team, (), family.team[0], family.team[1] + 1)
    active = jnp.arange(n_slots) < team
    starts = _starts(k_starts, family, n_slots)
    rects = _obstacles(k_rects, family, starts, active, m_slots)
    valid = rects[:, 2] > 0
    starts, rects = _mirrored(starts, rects, valid, jax.random.bernoulli(k_flip, 0.5, (2,)), base.size)
    starts = jnp.where(active[:, None], starts, jnp.asarray(PARKED_SEARCHER))
    centre = jnp.sum(jnp.where(active[:, None], starts, 0.0), 0) / team
    toward = jnp.arctan2(base.size / 2 - centre[1], base.size / 2 - centre[0])  # the team faces the centre
    world = base.world._replace(obstacles=rects, obstacle_valid=valid, starts=starts, active=active,
                                evasive=jax.random.bernoulli(k_evader), start_heading=toward.astype(jnp.float32),
                                draws_layout=jnp.asarray(False))  # fmt: skip
    env = Env(base.spec, world)
    free, radar0, covered = fixed_layout_start(env)
    return Env(base.spec, world._replace(free=free, start_radar=radar0, start_covered=covered))


@partial(jax.jit, static_argnums=1)
def draw_many(seeds: jax.Array, family: Family, base: Env) -> Env:
    """The worlds of `seeds` [E], stacked on a leading axis of the world's leaves (one program per family and spec)."""
    return jax.vmap(lambda s: draw(s, family, base))(seeds)


def is_valid(env: Env, family: Family) -> jax.Array:
    """Whether one drawn world keeps the family's promises (an independent check of `draw`, for the tests)."""
    w, size = env.world, env.size
    rects, valid, active = w.obstacles, w.obstacle_valid, w.active
    inside = jnp.all(jnp.where(valid[:, None], (rects >= 0) & (rects <= size), True))
    starts_in = jnp.all(jnp.where(active[:, None], (w.starts >= 0) & (w.starts <= size), True))
    hit = inside_rects(w.starts, rects, family.start_clearance - 1e-3) & active[:, None] & valid[None]
    gaps = jax.vmap(lambda r: jnp.all(((r[2] + family.min_gap - 1e-3 <= rects[:, 0]) | (rects[:, 2] + family.min_gap - 1e-3 <= r[0])
                                       | (r[3] + family.min_gap - 1e-3 <= rects[:, 1]) | (rects[:, 3] + family.min_gap - 1e-3 <= r[1]))
                                      | ~valid | jnp.all(rects == r, -1)))(rects)  # fmt: skip
    # some point of the area is more than R from every start, clear of the obstacles (the evader can spawn)
    g = (jnp.arange(50) + 0.5) * size / 50
    pts = jnp.stack(jnp.meshgrid(g, g), -1).reshape(-1, 2)
    unseen = jnp.all(jnp.where(active, length2(pts[:, None] - w.starts[None]) > w.sensing_radius**2, True), -1)
    clear = ~jnp.any(inside_rects(pts, rects, w.evader_spawn_margin) & valid, -1)
    team = jnp.sum(active)
    return (inside & starts_in & ~jnp.any(hit) & jnp.all(gaps | ~valid) & jnp.any(unseen & clear)
            & (team >= family.team[0]) & (team <= family.team[1]))  # fmt: skip
