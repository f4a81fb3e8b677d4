"""How both envs read their arguments: the scenario, its overrides and the config; the action's dtype."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import numpy as np

from mecanum_gym.envs.simulator import SimulationConfig
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.scenarios import Scenario

__all__ = ["check_env_kwargs", "check_real_dtype", "split_kwargs"]

_CONFIG_KEYS = frozenset(f.name for f in fields(SimulationConfig))


#: ``dtype.kind`` of the real numbers an action may be given in (signed and unsigned integers, floats).
_REAL_KINDS = frozenset("iuf")


def check_real_dtype(array: np.ndarray, name: str) -> None:
    """Refuse an action array that does not hold real numbers (booleans, complex, strings, objects...).

    :raises ValueError: naming ``name`` and the dtype.
    """
    if array.dtype.kind not in _REAL_KINDS:
        raise ValueError(f"{name} must be real numbers, got dtype {array.dtype}")


def split_kwargs(
    scenario: str | dict[str, Any] | Scenario, kwargs: dict[str, Any]
) -> tuple[Scenario, SimulationConfig]:
    """Split an env's keyword arguments into the scenario (with its overrides) and the config.

    :raises ValueError: an unknown argument, scenario or field.
    """
    config = SimulationConfig(**{k: v for k, v in kwargs.items() if k in _CONFIG_KEYS})
    overrides = {k: v for k, v in kwargs.items() if k not in _CONFIG_KEYS}
    return make_scenario(scenario, **overrides), config


def check_env_kwargs(value: Any, where: str) -> dict[str, Any]:
    """A copy of the env arguments ``value`` (``scenario`` and the rest), after building what they describe.

    :raises ValueError: not a mapping (naming ``where``), or a bad scenario or config.
    """
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be a mapping of MecanumTrack-v0 arguments, got {value!r}")
    kwargs = dict(value)
    split_kwargs(kwargs.get("scenario", "paper"), {k: v for k, v in kwargs.items() if k != "scenario"})
    return kwargs
