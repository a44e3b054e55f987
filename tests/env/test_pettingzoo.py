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
