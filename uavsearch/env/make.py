"""`make`: the parameters of a named scenario or of a YAML/JSON map file, with overrides.

It sits above both sources: `scenarios.py` holds the presets and `maps.py` reads files (a file
may start from a preset), and neither imports this module.
"""

from __future__ import annotations

import dataclasses

from uavsearch.env.maps import is_map_file, load_map, map_keys
from uavsearch.env.params import EnvParams, unread
from uavsearch.env.scenarios import EVADERS, SCENARIOS
from uavsearch.env.worlds import parse as family_of


def make(scenario: str = "S0", evader: str | None = None, **overrides) -> EnvParams:
    """Build the parameters of a named scenario or of a YAML/JSON map file.

    Args:
      scenario: a name from SCENARIOS, or a path ending in .yaml/.yml/.json.
      evader: "random" or "evasive"; None keeps the scenario's own (a map file's `evader:`, else
        the presets' "evasive").
      overrides: EnvParams fields to change.
    Returns:
      validated EnvParams.
    """
    if evader is not None and evader not in EVADERS:
        raise ValueError(f"evader={evader!r} is unknown; valid: {', '.join(EVADERS)}")
    _check_keys(overrides)
    if scenario in SCENARIOS:
        params = SCENARIOS[scenario]() if evader is None else SCENARIOS[scenario](evader)
    elif family_of(scenario) is not None:
        raise ValueError(f"scenario={scenario!r} is a family of worlds, one drawn per episode: `uavsearch evaluate` "
                         "(--scenario, --scenarios) and `uavsearch render` take it; one parameter set cannot hold it")  # fmt: skip
    elif is_map_file(scenario):
        params = load_map(scenario)
        params = params if evader is None else params.replace(evader=evader)
    else:
        raise ValueError(
            f"scenario={scenario!r} is unknown; valid: {', '.join(SCENARIOS)}, family:train, family:test, "
            "family-static:train, family-static:test or a .yaml/.json file"
        )
    return params.replace(**overrides) if overrides else params


def _check_keys(overrides: dict) -> None:
    """A ValueError naming the first override that is not an EnvParams field."""
    fields = {f.name for f in dataclasses.fields(EnvParams)}
    for key, value in overrides.items():
        if key not in fields:
            raise ValueError(f"{key}={value!r}: {key!r} is not an EnvParams field")


def unread_changes(scenario: str = "S0", evader: str | None = None, **overrides) -> list[str]:
    """Why each change a user made (a map file's key, an override) changes nothing in these parameters, if any does.
    For a family the overrides are read against the rules its worlds share (`Family.base`)."""
    family = family_of(scenario)
    if family is None:
        return unread(make(scenario, evader, **overrides), map_keys(scenario) + list(overrides))
    _check_keys(overrides)
    return unread(family[0].base().replace(**overrides), list(overrides))
