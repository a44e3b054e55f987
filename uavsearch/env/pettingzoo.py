"""PettingZoo ParallelEnv adapter over the JAX core (numpy in, numpy out).

Actions are **normalised to [-1, 1]^2** per searcher and scaled to Table 1's physical bounds
(a_v in [-1, 1] m/s^2, a_theta in [-pi/3, pi/3] rad/s) inside the adapter. `parallel_env` maps them
linearly by default (`accel_action="symmetric"`: a_v = u_v, so 0 is no acceleration and each half of
the box is its half of the range), which is what a library that knows nothing of ours (TorchRL,
BenchMARL) assumes. `accel_action="thrust"` is the mapping our learners train with (a_v =
clip(1 + 2 u_v, -1, 1): u_v = 0 is full thrust and the upper half of the box all of it), for acting
with our policies or comparing with them. Observations are the core's local observations (float32,
inside `observation_space`, a box of +-OBS_BOUND); `state()` is the critic's global state. Usage::

    from uavsearch.env.pettingzoo import parallel_env
    env = parallel_env(scenario="S0", evader="evasive", render_mode="rgb_array")
    obs, infos = env.reset(seed=0)
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from uavsearch.env.core import reset as core_reset
from uavsearch.env.core import step_env
from uavsearch.env.dynamics import scale_actions
from uavsearch.env.observation import global_state, global_state_size, obs_size
from uavsearch.env.make import make
from uavsearch.env.maps import map_keys

OBS_BOUND = 1.5  # |obs| <= 1.45 always: distances / L reach sqrt(2), positions overshoot by a step


@functools.lru_cache(maxsize=None)
def _compiled(params):
    """Jitted reset and step for one parameter set (shared by every adapter instance)."""
    reset = jax.jit(lambda key: core_reset(key, params))

    def _step(key, state, unit_actions):
        obs, state, reward, term, trunc, info = step_env(key, state, scale_actions(unit_actions, params), params)
        return obs, state, reward, term, trunc, info["global_state"], info["success"], info["collision"], info["departure"]

    return reset, jax.jit(_step), jax.jit(lambda s: global_state(s, params))


class UAVSearchParallelEnv(ParallelEnv):
    """Multi-UAV cooperative search as a PettingZoo parallel environment."""

    metadata = {"render_modes": ["rgb_array"], "name": "uavsearch_v0", "is_parallelizable": True}

    def __init__(self, params, render_mode: str | None = None):
        """Wrap validated EnvParams (their accel_action maps the actions); render_mode is None or "rgb_array"."""
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode={render_mode!r} must be None or 'rgb_array'")
        self.params = params
        self.render_mode = render_mode
        self.possible_agents = [f"searcher_{i}" for i in range(params.n_agents)]
        self.agents: list[str] = []
        o = obs_size(params)
        self._obs_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (o,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.state_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (global_state_size(params),), np.float32)
        self._reset, self._step, self._global = _compiled(params)
        self._key = jax.random.PRNGKey(0)
        self._state = None

    def observation_space(self, agent: str) -> spaces.Box:
        """Box of one searcher's observation."""
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        """Box of one searcher's normalised action (a_v, a_theta) in [-1, 1]^2."""
        return self._act_space

    def _obs_dict(self, obs) -> dict[str, np.ndarray]:
        """Per-agent numpy observations."""
        obs = np.asarray(obs, dtype=np.float32)
        return {a: obs[i] for i, a in enumerate(self.possible_agents)}

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode; the same seed gives the same episode for the same actions."""
        if seed is not None:
            self._key = jax.random.PRNGKey(seed)
        self._key, k_reset = jax.random.split(self._key)
        obs, self._state = self._reset(k_reset)
        self.agents = list(self.possible_agents)
        return self._obs_dict(obs), {a: {} for a in self.agents}

    def step(self, actions: dict[str, np.ndarray]):
        """Apply one normalised action per live agent; missing agents get zero action."""
        if not self.agents:
            raise RuntimeError("step() called on a finished episode; call reset() first")
        unit = np.zeros((self.params.n_agents, 2), np.float32)
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                unit[i] = np.asarray(actions[a], dtype=np.float32).reshape(2)
        self._key, k_step = jax.random.split(self._key)
        obs, self._state, reward, term, trunc, _, success, collision, departure = self._step(
            k_step, self._state, jnp.asarray(unit)
        )
        r, te, tr = float(reward), bool(term), bool(trunc)
        info = {"success": bool(success), "collision": bool(collision), "departure": bool(departure)}
        agents = self.agents
        if te or tr:
            self.agents = []
        return (
            self._obs_dict(obs),
            {a: r for a in agents},
            {a: te for a in agents},
            {a: tr for a in agents},
            {a: dict(info) for a in agents},
        )

    def state(self) -> np.ndarray:
        """The centralised critic's global state."""
        return np.asarray(self._global(self._state), dtype=np.float32)

    def render(self):
        """An RGB frame of the current state (render_mode "rgb_array"), else None."""
        if self.render_mode != "rgb_array" or self._state is None:
            return None
        from uavsearch.env.render import render_frame

        return render_frame(jax.tree.map(np.asarray, self._state), self.params)

    def close(self) -> None:
        """Nothing to release."""


def parallel_env(scenario: str = "S0", evader: str | None = None, render_mode: str | None = None,
                 accel_action: str | None = None, **overrides):  # fmt: skip
    """Build the adapter for a named scenario (or map file) and evader strategy.

    accel_action: "symmetric" (the action box maps linearly onto Table 1's bounds) or "thrust" (our
      learners' mapping, see the module docstring); None is "symmetric" unless a map file names its own.
    overrides: EnvParams fields to change.
    """
    if accel_action is None and "accel_action" not in map_keys(scenario):
        accel_action = "symmetric"
    if accel_action is not None:
        overrides["accel_action"] = accel_action
    return UAVSearchParallelEnv(make(scenario, evader, **overrides), render_mode=render_mode)
