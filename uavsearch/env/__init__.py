"""The multi-UAV search environment: parameters, scenarios, reset/step."""

from uavsearch.env.core import critic_inputs, reset, step, step_env
from uavsearch.env.observation import GraphObs, global_state_size, obs_size
from uavsearch.env.params import EnvParams
from uavsearch.env.make import make
from uavsearch.env.scenarios import EVADERS, SCENARIOS
from uavsearch.env.state import FOCUSED, PHASE_NAMES, SEARCH, TRACK, EnvState

__all__ = [
    "EnvParams", "EnvState", "GraphObs", "make", "reset", "step", "step_env", "critic_inputs",
    "obs_size", "global_state_size", "SCENARIOS", "EVADERS", "SEARCH", "TRACK", "FOCUSED", "PHASE_NAMES",
]  # fmt: skip
