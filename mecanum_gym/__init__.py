"""MecanumTrack: a Gymnasium environment for trajectory tracking with a four-Mecanum-wheel robot.

``import mecanum_gym`` registers ``MecanumTrack-v0`` (single env, with a native vector twin for
``gymnasium.make_vec``). The simulator and its compiled kernel load on first use, so the import
stays light.

The package is layered by concern: :mod:`mecanum_gym.physics` (the compiled kernel and the layout
of its arrays), :mod:`mecanum_gym.scenario` (what is simulated, as plain data),
:mod:`mecanum_gym.envs` (the Gymnasium envs) and :mod:`mecanum_gym.evaluation` (metrics and the
seed-paired evaluation); each imports only those before it. :mod:`mecanum_gym.specs` checks the
plain data of all of them.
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
        entry_point="mecanum_gym.envs.env:MecanumTrackEnv",
        vector_entry_point="mecanum_gym.envs.vector_env:MecanumTrackVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )

_LAZY = {
    "ACTION_SIZE": "mecanum_gym.physics.layout",
    "NUM_WHEELS": "mecanum_gym.physics.layout",
    "OBS_SIZE": "mecanum_gym.physics.layout",
    "MecanumTrackEnv": "mecanum_gym.envs.env",
    "MecanumTrackVectorEnv": "mecanum_gym.envs.vector_env",
    "RobotParams": "mecanum_gym.scenario.robot",
    "Scenario": "mecanum_gym.scenario.scenarios",
    "PRESETS": "mecanum_gym.scenario.presets",
    "make_scenario": "mecanum_gym.scenario.presets",
    "SimulationConfig": "mecanum_gym.envs.simulator",
    "episode_metrics": "mecanum_gym.evaluation.metrics",
    "aggregate_metrics": "mecanum_gym.evaluation.metrics",
    "EpisodeRecorder": "mecanum_gym.evaluation.metrics",
    "batch_metrics": "mecanum_gym.evaluation.metrics",
    "evaluate": "mecanum_gym.evaluation.episodes",
    "EvaluationResult": "mecanum_gym.evaluation.episodes",
}

__all__ = ["ENV_ID", "MAX_EPISODE_STEPS", "__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'mecanum_gym' has no attribute {name!r}")
