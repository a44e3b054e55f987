"""Coverage grid: disc areas, unions and newly explored cells against a brute-force cell test."""

import math

import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from uavsearch.env import grid

G, CELL = 100, 10.0
CENTRES = (np.arange(G) + 0.5) * CELL


def brute_disc(c, r):
    """[G, G] bool (row = y) of cell centres within r of c, by direct test."""
    x, y = np.meshgrid(CENTRES, CENTRES)
    return (x - c[0]) ** 2 + (y - c[1]) ** 2 <= r**2


def bits_to_bool(bits):
    return np.asarray(grid.unpack(bits, G))


def test_disc_area_within_two_percent_of_pi_r2():
    area = float(grid.count(grid.disc_bits(jnp.array([500.0, 500.0]), 200.0, G, CELL))) * CELL**2
    assert abs(area - math.pi * 200**2) / (math.pi * 200**2) < 0.02


def test_clipped_disc_area_within_two_percent():
    # independent reference: the disc clipped to the area, integrated on a 0.5 m lattice
    for c in ([0.0, 0.0], [80.0, 80.0], [1000.0, 450.0]):
        xs = np.arange(0.25, 1000, 0.5)
        x, y = np.meshgrid(xs, xs, sparse=True)
        exact = np.sum((x - c[0]) ** 2 + (y - c[1]) ** 2 <= 200.0**2) * 0.25
        area = float(grid.count(grid.disc_bits(jnp.array(c), 200.0, G, CELL))) * CELL**2
        assert abs(area - exact) / exact < 0.02, (c, area, exact)


@settings(max_examples=40, deadline=None)
@given(st.floats(-100, 1100), st.floats(-100, 1100), st.floats(0, 400))
def test_disc_bits_match_brute_force(x, y, r):
    got = bits_to_bool(grid.disc_bits(jnp.array([x, y], jnp.float32), jnp.float32(r), G, CELL))
    want = brute_disc(np.array([x, y], np.float32), np.float32(r))
    # cells whose centre lies within float rounding of the rim may differ
    x_, y_ = np.meshgrid(CENTRES, CENTRES)
    rim = np.abs(np.hypot(x_ - x, y_ - y) - r) < 1e-3
    assert np.array_equal(got[~rim], want[~rim])


def test_union_and_new_area_on_constructed_layout():
    a, b = np.array([300.0, 300.0]), np.array([520.0, 300.0])
    explored = grid.disc_bits(jnp.array(a), 200.0, G, CELL)
    now = grid.union(jnp.stack([grid.disc_bits(jnp.array(a), 200.0, G, CELL), grid.disc_bits(jnp.array(b), 200.0, G, CELL)]))
    union_cells = int(grid.count(now))
    new_cells = int(grid.count(now & ~explored))
    assert union_cells == int(np.sum(brute_disc(a, 200) | brute_disc(b, 200)))
    assert new_cells == int(np.sum(brute_disc(b, 200) & ~brute_disc(a, 200)))
    assert 0 < new_cells < union_cells


def test_obstacle_cells_are_excluded():
    rects = jnp.array([[215.0, 215.0, 285.0, 285.0], [0.0, 0.0, 30.0, 1000.0]])
    free = bits_to_bool(grid.free_bits(rects, G, CELL))
    x, y = np.meshgrid(CENTRES, CENTRES)
    blocked = ((x >= 215) & (x <= 285) & (y >= 215) & (y <= 285)) | (x <= 30)
    assert np.array_equal(free, ~blocked)
    # centres 215, 225, ..., 285 lie in the closed square: 8 x 8 cells; x <= 30: 3 columns
    assert int(grid.count(grid.free_bits(rects, G, CELL))) == G * G - 64 - 300


def test_visit_counters_count_and_saturate():
    masks = [grid.disc_bits(jnp.array([100.0 * k, 500.0]), 250.0, G, CELL) for k in range(10)]
    planes = (jnp.zeros_like(masks[0]),) * 3
    want = np.zeros((G, G), int)
    for m in masks:
        planes = grid.add_visits(planes, m)
        want += bits_to_bool(m)
    np.testing.assert_array_equal(np.asarray(grid.visit_counts(planes, G)), np.minimum(want, 7))


@settings(max_examples=20, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 1050), st.floats(-50, 1050)), min_size=1, max_size=4))
def test_discs_union_equals_the_brute_force_union(centres):
    got = bits_to_bool(grid.discs_union(jnp.array(centres, jnp.float32), jnp.float32(200.0), G, CELL))
    cs = np.array(centres, np.float32)
    want = np.any([brute_disc(c, 200.0) for c in cs], axis=0)
    x_, y_ = np.meshgrid(CENTRES, CENTRES)
    rim = np.any([np.abs(np.hypot(x_ - c[0], y_ - c[1]) - 200.0) < 1e-3 for c in cs], axis=0)
    assert np.array_equal(got[~rim], want[~rim])


def test_without_visit_counts_every_other_output_and_state_field_is_the_same():
    """visit_count_bits=0 keeps no counters; nothing else reads them, so an auto-resetting rollout (S3: obstacles
    drawn per episode, an episode ending within it) gives the same observations, rewards, ends and state."""
    import dataclasses

    import jax

    from uavsearch.env import make
    from uavsearch.env.core import reset, step

    def rollout(params, n_steps=160):
        bound = jnp.array([params.accel_max, params.turn_rate_max])
        _, s = reset(jax.random.PRNGKey(3), params)

        def body(s, k):
            k_a, k_s = jax.random.split(k)
            a = jax.random.uniform(k_a, (params.n_agents, 2), minval=-0.5, maxval=0.5) * bound
            obs, s, r, term, trunc, _ = step(k_s, s, a, params)
            return s, (s, obs, r, term, trunc)

        return jax.jit(lambda: jax.lax.scan(body, s, jax.random.split(jax.random.PRNGKey(4), n_steps))[1])()

    counted = make("S3", "random")
    assert counted.visit_count_bits == 4
    (s4, *out4), (s0, *out0) = rollout(counted), rollout(dataclasses.replace(counted, visit_count_bits=0))
    assert len(s4.visits) == 4 and s0.visits == ()
    assert np.any(np.asarray(s4.visits[1]) != 0)  # some cell entered view twice: the counters did count
    assert np.asarray(out4[2] | out4[3]).any()  # an episode ended and the environment reset within the rollout
    for a, b in zip(jax.tree.leaves((s4._replace(visits=()), *out4)), jax.tree.leaves((s0, *out0))):
        if np.issubdtype(np.asarray(a).dtype, np.floating):  # two programs: XLA may round them apart (bitwise here)
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-6, atol=1e-5)
        else:
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
