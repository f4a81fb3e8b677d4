"""MecanumTrack: a Gymnasium environment for trajectory tracking with a four-Mecanum-wheel robot.

``import mecanum_gym`` registers ``MecanumTrack-v0`` (single env, with a native vector twin for
``gymnasium.make_vec``). The simulator and its compiled kernel load on first use, so the import
stays light.
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

ENV_ID = "MecanumTrack-v0"

#: The registered ``max_episode_steps``: the default episode, the ``paper`` scenario's 30 s at the
#: default 10 ms control period. ``gym.make`` and ``gym.make_vec`` apply it; the env also truncates
#: at its own ``duration / control_period``, and the earlier of the two ends an episode.
MAX_EPISODE_STEPS = 3000

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="mecanum_gym.env:MecanumTrackEnv",
        vector_entry_point="mecanum_gym.vector_env:MecanumTrackVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

_LAZY = {
    "MecanumTrackEnv": "mecanum_gym.env",
    "MecanumTrackVectorEnv": "mecanum_gym.vector_env",
    "RobotParams": "mecanum_gym.robot",
    "Scenario": "mecanum_gym.scenarios",
    "PRESETS": "mecanum_gym.scenarios",
    "make_scenario": "mecanum_gym.scenarios",
    "SimulationConfig": "mecanum_gym.simulator",
    "episode_metrics": "mecanum_gym.metrics",
    "aggregate_metrics": "mecanum_gym.metrics",
    "EpisodeRecorder": "mecanum_gym.metrics",
    "batch_metrics": "mecanum_gym.metrics",
    "evaluate": "mecanum_gym.evaluation",
    "EvaluationResult": "mecanum_gym.evaluation",
}

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mecanum_gym' has no attribute {name!r}")
