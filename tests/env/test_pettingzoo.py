"""PettingZoo adapter: the official parallel API test, observation bounds, and a multi-step seed test."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from uavsearch.env.pettingzoo import parallel_env


@pytest.fixture(scope="module")
def env():
    return parallel_env(scenario="S0", evader="evasive", render_mode="rgb_array")


def test_parallel_api(env):
    parallel_api_test(env, num_cycles=200)


def test_observations_stay_in_space_for_1000_steps(env):
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=1)
    episodes = 0
    for _ in range(1000):
        if not env.agents:
            obs, _ = env.reset()
            episodes += 1
        for a, o in obs.items():
            assert env.observation_space(a).contains(o), (a, o.min(), o.max())
        obs, *_ = env.step({a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents})
    assert episodes >= 3
    assert env.state_space.contains(env.state())


def _rollout(env, seed, n):
    rng = np.random.default_rng(123)
    obs, _ = env.reset(seed=seed)
    trace = []
    for _ in range(n):
        if not env.agents:
            obs, _ = env.reset()
        acts = {a: rng.uniform(-1, 1, 2).astype(np.float32) for a in env.agents}
        obs, rew, term, trunc, _ = env.step(acts)
        trace.append((np.stack(list(obs.values())), list(rew.values()), list(term.values()), list(trunc.values())))
    return trace


def test_multi_step_seed_reproducibility():
    a = _rollout(parallel_env("S0", "evasive"), seed=5, n=300)
    b = _rollout(parallel_env("S0", "evasive"), seed=5, n=300)
    c = _rollout(parallel_env("S0", "evasive"), seed=6, n=300)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(a, c))


def test_render_and_bad_mode(env):
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8 and frame.std() > 0
    with pytest.raises(ValueError, match="render_mode='human'"):
        parallel_env(render_mode="human")


@pytest.mark.parametrize("mapping,u_v,expected_dv", [
    ("symmetric", 0.0, 0.0), ("symmetric", 0.5, 0.5), ("symmetric", -0.5, -0.5), ("symmetric", 1.0, 1.0),
    ("thrust", 0.0, 1.0), ("thrust", 0.5, 1.0), ("thrust", -0.25, 0.5), ("thrust", -1.0, -1.0),
])  # fmt: skip
def test_the_action_box_maps_as_documented(mapping, u_v, expected_dv):
    # by hand (Table 1, dt = 1 s, start speed 10 m/s inside [9, 11]): linear a_v = u_v m/s^2 by default,
    # our learners' a_v = clip(1 + 2 u_v, -1, 1) when asked; the speed changes by a_v dt in one step
    env = parallel_env("S0", "evasive") if mapping == "symmetric" else parallel_env("S0", "evasive", accel_action=mapping)
    assert env.params.accel_action == mapping
    env.reset(seed=0)
    before = np.asarray(env._state.speed).copy()
    env.step({a: np.array([u_v, 0.0], np.float32) for a in env.agents})
    np.testing.assert_allclose(np.asarray(env._state.speed) - before, expected_dv, atol=1e-5)


def test_a_map_that_names_its_action_mapping_keeps_it(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("accel_action: thrust\n")
    assert parallel_env(str(path)).params.accel_action == "thrust"
    assert parallel_env(str(path), accel_action="symmetric").params.accel_action == "symmetric"
    (tmp_path / "plain.yaml").write_text("max_steps: 50\n")
    assert parallel_env(str(tmp_path / "plain.yaml")).params.accel_action == "symmetric"
