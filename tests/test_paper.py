"""The paper experiment, its ranking of the controllers, its figures and the robustness study."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from conftest import record_episode

import baselines
from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.evaluation.metrics import METRICS, episode_metrics
from train.paper import (
    PAPER_METRICS,
    ROBUSTNESS_SEEDS,
    main,
    paper_metrics,
    paper_table,
    rank_controllers,
    run_paper,
)
from train.policies import scripted_policy


def single_env_metrics(controller: str) -> dict[str, float]:
    """The controller stepped in a single ``paper`` env, scored from its own records."""
    env = MecanumTrackEnv(scenario="paper")
    recorder = record_episode(env, baselines.make(controller, env), seed=0)
    return episode_metrics(recorder, torque_limit=env.torque_limit)


def table_ranks(table: str) -> dict[str, dict[str, int]]:
    """``{metric: {controller: rank}}`` read back from the cells ``value (rank)`` of the table."""
    rows = [line.strip("|").split("|") for line in table.splitlines() if line.startswith("|")]
    header = [cell.strip().split(" [")[0] for cell in rows[0]]
    ranks: dict[str, dict[str, int]] = {name: {} for name in header[1:]}
    for row in rows[2:]:
        controller = row[0].strip().lower()
        for name, cell in zip(header[1:], row[1:], strict=True):
            ranks[name][controller] = int(cell.strip().split("(")[1].rstrip(")"))
    return ranks


@pytest.mark.slow
def test_the_paper_table_reports_the_ranking_recomputed_from_single_envs() -> None:
    recomputed = {controller: single_env_metrics(controller) for controller in baselines.PAPER_CONTROLLERS}
    expected: dict[str, dict[str, int]] = {}
    for name in PAPER_METRICS:
        values = {c: m[name] for c, m in recomputed.items()}
        # Competition ranking, lower is better: 1 + the number of strictly better controllers.
        expected[name] = {c: 1 + sum(other < v for other in values.values()) for c, v in values.items()}
    metrics = paper_metrics(run_paper())
    assert table_ranks(paper_table(metrics)) == expected
    assert rank_controllers(metrics) == expected
    for controller, values in recomputed.items():
        for name in PAPER_METRICS:
            assert metrics[controller][name] == pytest.approx(values[name], rel=1e-9, abs=1e-15)


def test_rank_controllers_ties_nan_and_direction() -> None:
    metrics = {
        "a": {"iae": 2.0, "peak_torque": 30.0, "duration": 10.0, "disturbance_rmse": math.nan},
        "b": {"iae": 1.0, "peak_torque": 30.0, "duration": 30.0, "disturbance_rmse": 0.5},
        "c": {"iae": 3.0, "peak_torque": 20.0, "duration": 30.0, "disturbance_rmse": 0.7},
    }
    ranks = rank_controllers(metrics, ["iae", "peak_torque", "duration", "disturbance_rmse"])
    assert ranks["iae"] == {"a": 2, "b": 1, "c": 3}
    assert ranks["peak_torque"] == {"a": 2, "b": 2, "c": 1}
    assert ranks["duration"] == {"a": 3, "b": 1, "c": 1}  # a longer episode is better
    assert ranks["disturbance_rmse"] == {"a": None, "b": 1, "c": 2}
    assert "| a | 2 (2) |" in paper_table(metrics, ["iae"])


@pytest.mark.parametrize("duration", [3.0, 12.0])
@pytest.mark.slow
def test_mecanum_paper_writes_the_figures_and_metrics(
    duration: float, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["--out", str(tmp_path), "--duration", str(duration)]) == 0
    for name in ("fig2_trajectory", "fig3_disturbance_zoom", "fig4_x_error", "fig5_y_error", "fig6_torques"):
        data = (tmp_path / f"{name}.png").read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and len(data) > 10_000, name
    written = json.loads((tmp_path / "metrics.json").read_text())
    expected = paper_metrics(run_paper({"duration": duration}))
    assert list(written) == list(baselines.PAPER_CONTROLLERS)
    for controller, values in expected.items():
        assert set(written[controller]) == set(METRICS)
        for name, value in values.items():
            assert written[controller][name] == (None if math.isnan(value) else value)
    # Without the disturbance (it starts at 10 s) its metrics are undefined.
    assert (written["pid"]["disturbance_rmse"] is None) == (duration < 10.0)
    assert capsys.readouterr().out.strip() == paper_table(expected)


def test_robustness_scenarios_with_one_seed_are_deterministic() -> None:
    factory = lambda env: scripted_policy("pid", env)  # noqa: E731
    for scenario, count in ROBUSTNESS_SEEDS.items():
        result = evaluate(factory, scenario, [0, 1], {"duration": 1.0})
        first, second = result.episodes
        same = all(first[k] == second[k] or (math.isnan(first[k]) and math.isnan(second[k])) for k in first)
        assert same == (count == 1), scenario


def test_mecanum_paper_robustness_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--robustness", "--seeds", "3", "--duration", "1", "--out", str(tmp_path)]) == 0
    table = capsys.readouterr().out.strip()
    assert (tmp_path / "robustness.md").read_text().strip() == table
    lines = table.splitlines()
    assert len(lines) == 2 + len(baselines.CONTROLLERS) * len(ROBUSTNESS_SEEDS)  # all five, each scenario
    assert lines[0].startswith("| policy | scenario | episodes | failures |")
    with (tmp_path / "robustness_episodes.csv").open() as file:
        rows = list(csv.DictReader(file))
    seeds = {name: 1 if count == 1 else 3 for name, count in ROBUSTNESS_SEEDS.items()}
    assert len(rows) == len(baselines.CONTROLLERS) * sum(seeds.values())
    assert (tmp_path / "robustness.png").stat().st_size > 10_000
    summary = json.loads((tmp_path / "robustness.json").read_text())
    assert summary["settings"]["seeds"]["randomized"] == 3
    assert summary["results"]["nnasmc"]["randomized"]["position_rmse"]["n"] == 3
    assert summary["results"]["mpc"]["paper_s2r"]["position_rmse"]["n"] == 1


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--robustness", "--seeds", "0"], "--seeds must be >= 1"),
        (["--control-period", "0"], "control_period must be > 0"),
    ],
)
def test_mecanum_paper_rejects_bad_input(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*argv, "--duration", "0.1", "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
