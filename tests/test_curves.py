from __future__ import annotations

from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from train.curves import group_runs, main, read_evaluations

HEADER = "timesteps,position_rmse,settled_rmse,disturbance_rmse,control_energy,chattering,terminated\n"


def write_run(path: Path, rows: list[tuple[int, float]]) -> Path:
    path.mkdir(parents=True)
    lines = [f"{t},{e},{e / 2},{e},{100 + t / 100},{1.5},0.0\n" for t, e in rows]
    (path / "evaluations.csv").write_text(HEADER + "".join(lines))
    return path


def test_runs_are_grouped_by_name_without_the_seed(tmp_path: Path) -> None:
    runs = [tmp_path / "residual_sac_s0", tmp_path / "sac_s0", tmp_path / "residual_sac_s12"]
    groups = group_runs(runs)
    assert groups == {"residual_sac": [runs[0], runs[2]], "sac": [runs[1]]}


def test_sweep_trials_are_grouped_by_their_config() -> None:
    tune = Path("runs/sweeps/a/tune")
    runs = [tune / "residual_ppo_s0_ea40a_00000" / "run", tune / "residual_ppo_s1_ea40a_00001" / "run"]
    runs.append(tune / "sac_s0_ea40a_00002" / "run")
    assert group_runs(runs) == {"residual_ppo": runs[:2], "sac": runs[2:]}


def test_read_evaluations_gives_the_columns(tmp_path: Path) -> None:
    run = write_run(tmp_path / "a_s0", [(0, 0.03), (100, 0.02)])
    log = read_evaluations(run)
    np.testing.assert_array_equal(log["timesteps"], [0, 100])
    np.testing.assert_array_equal(log["settled_rmse"], [0.015, 0.01])
    with pytest.raises(FileNotFoundError, match="evaluations"):
        read_evaluations(tmp_path / "missing")


def test_the_command_writes_a_png(tmp_path: Path) -> None:
    runs = [
        write_run(tmp_path / "residual_sac_s0", [(0, 0.03), (100, 0.02), (200, 0.01)]),
        write_run(tmp_path / "residual_sac_s1", [(0, 0.03), (100, 0.025)]),
        write_run(tmp_path / "sac_s0", [(0, 1.0), (100, 0.5)]),
    ]
    out = tmp_path / "figs" / "curves.png"
    assert main([str(r) for r in runs] + ["--out", str(out)]) == 0
    image = matplotlib.image.imread(out)
    assert image.ndim == 3 and image.shape[1] > image.shape[0] > 100
    assert np.ptp(image[..., :3]) > 0.5
