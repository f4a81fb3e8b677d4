"""Every script of ``examples/`` runs, with arguments that keep it short, and says what it did."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from test_docs import ROOT, environment, workspace

#: script -> (fast arguments, a line it must print, slow)
EXAMPLES: dict[str, tuple[list[str], str, bool]] = {
    "track_and_plot.py": (["--duration", "3", "--out", "track.png"], "settled RMSE", False),
    "custom_scenario.py": (["--seeds", "2", "--duration", "5"], "nnasmc  settled RMSE", False),
    "sb3_vec_env.py": (
        ["--num-envs", "4", "--episodes", "4", "--duration", "3"],
        "SMC: mean episode reward",
        False,
    ),
    "compare_policies.py": (["--seeds", "10000-10001", "--out", "results/compare"], "best first", True),
    "train_residual.py": (
        ["--timesteps", "1024", "--n-envs", "4", "--seeds", "1"],
        "residual settled RMSE",
        True,
    ),
}


def test_every_example_is_run() -> None:
    assert sorted(p.name for p in (ROOT / "examples").glob("*.py")) == sorted(EXAMPLES)
    assert 4 <= len(EXAMPLES) <= 6


@pytest.mark.parametrize(
    "script",
    [pytest.param(name, marks=[pytest.mark.slow] if slow else []) for name, (_, _, slow) in EXAMPLES.items()],
)
def test_example_runs(script: str, tmp_path: Path) -> None:
    args, expected, _ = EXAMPLES[script]
    directory = workspace(tmp_path)
    result = subprocess.run(
        [sys.executable, f"examples/{script}", *args],
        cwd=directory,
        capture_output=True,
        text=True,
        env=environment(),
        timeout=1200,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert expected in result.stdout, result.stdout
    if script == "track_and_plot.py":
        assert (directory / "track.png").stat().st_size > 10_000
