"""Runs saved under earlier defaults: what their config.json meant, made explicit when it is read.

Nothing else in the package reads these: a run directory's config passes through `read_saved` (on
resume and on evaluation), so an old run evaluates as it was trained and a resume under today's
defaults is refused as another config.
"""

from __future__ import annotations

CONFIG_GENERATION = 2  # the defaults' generation; configs saved before the field existed are generation 1

# generation 1's environment defaults where today's differ (before the aligned reading)
GENERATION_1 = {"reward": "paper", "obs_time": False, "obs_detection": False, "obs_since_loss": False,
                "accel_action": "symmetric"}  # fmt: skip
# generation 1's trainer defaults where today's differ, by algorithm
GENERATION_1_TRAINER = {"mappo": {"value_norm": False}}


def read_saved(fields: dict) -> dict:
    """A saved config.json's fields as the config that was trained: generation 1 (no `config_generation`
    key) meant `GENERATION_1`'s environment and `GENERATION_1_TRAINER`'s settings, so those are made
    explicit (what the config names itself stays)."""
    if "config_generation" in fields:
        return fields
    fields = dict(fields, config_generation=1)
    env_set = list(fields.get("env_set") or [])
    named = {item.partition("=")[0] for item in env_set}
    fields["env_set"] = [f"{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in GENERATION_1.items()
                         if k not in named] + env_set  # fmt: skip
    for k, v in GENERATION_1_TRAINER.get(fields.get("algo"), {}).items():
        fields.setdefault(k, v)
    return fields
