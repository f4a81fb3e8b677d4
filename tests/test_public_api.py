"""The public names of the three packages, as their ``__all__`` listed them before the subpackages:
each still imports from the package, and each package still lists it."""

from __future__ import annotations

import importlib

import pytest

PUBLIC: dict[str, tuple[str, ...]] = {
    "mecanum_gym": (
        "ENV_ID", "EpisodeRecorder", "EvaluationResult", "MAX_EPISODE_STEPS", "MecanumTrackEnv",
        "MecanumTrackVectorEnv", "PRESETS", "RobotParams", "Scenario", "SimulationConfig", "__version__",
        "aggregate_metrics", "batch_metrics", "episode_metrics", "evaluate", "make_scenario",
    ),
    "baselines": (
        "ADRCPolicy", "CONTROLLERS", "ControlContext", "MPCPolicy", "NNASMCPolicy", "PAPER_CONTROLLERS",
        "PIDPolicy", "SMCPolicy", "ScriptedPolicy",
        "check_options", "control_context", "make",
    ),
    "agents": (
        "ALGORITHMS", "ConcatVecEnv", "DEFAULT_SCALE", "LearnedPolicy", "NativeVecEnv", "PolicySpec",
        "ResidualSpec", "ResidualVecEnv", "ResidualWrapper", "compose_action", "extend_observation",
        "load_policy", "make_env", "make_model", "make_native_vec_env", "make_training_envs",
        "residual_vec_env", "save_policy", "zero_last_layer",
    ),
}  # fmt: skip


@pytest.mark.parametrize(
    ("package", "name"), [(package, name) for package, names in PUBLIC.items() for name in names]
)
def test_public_name_imports(package: str, name: str) -> None:
    module = importlib.import_module(package)
    assert name in module.__all__
    exec(f"from {package} import {name}", {})  # the statement a user writes
    assert getattr(module, name) is not None
