"""mecanum-sweep and mecanum-tune on a local Ray: tiny sweeps, a failing trial, resuming, a short study."""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from typing import Any

import pytest
import yaml

import baselines
from mecanum_gym.evaluation.episodes import evaluate
from train.ray_cluster import start_ray
from train.sweep import load_sweep
from train.sweep import main as sweep_main
from train.tune import default_point, run_study
from train.tune import main as tune_main
from train.tuned import read_options, read_record

ROOT = Path(__file__).resolve().parents[1]
TINY = {
    "timesteps": 96,
    "n_envs": 1,
    "env": {"duration": 6.0},
    "hyperparameters": {
        "n_steps": 32,
        "batch_size": 32,
        "n_epochs": 1,
        "policy_kwargs": {"net_arch": [8, 8]},
    },
    "evaluation": {"every": 32, "episodes": 2, "env": {"scenario": "randomized", "duration": 6.0}},
    "checkpoint": {"every": 32},
}


@pytest.fixture(scope="module")
def local_ray() -> Iterator[None]:
    import ray

    start_ray(None, num_cpus=2)
    yield
    ray.shutdown()


def write_sweep(directory: Path, seeds: list[int], *, failing: bool = False, **changes: Any) -> Path:
    """A sweep of the shipped residual PPO config cut down to seconds, and optionally a config that fails."""
    configs = [str(ROOT / "train" / "configs" / "residual_ppo.yaml")]
    if failing:
        values = yaml.safe_load((ROOT / "train" / "configs" / "residual_ppo.yaml").read_text())
        values["name"] = "diverging"
        values["hyperparameters"]["learning_rate"] = float("nan")
        (directory / "diverging.yaml").write_text(yaml.safe_dump(values))
        configs.append("diverging.yaml")
    sweep = {
        "name": "tiny",
        "configs": configs,
        "seeds": seeds,
        "overrides": TINY,
        "test": {"scenarios": ["randomized"], "seeds": "10000-10001", "env": {"duration": 6.0}},
        "baseline": "nnasmc",
        **changes,
    }
    path = directory / "sweep.yaml"
    path.write_text(yaml.safe_dump(sweep))
    return path


def read_trials(out: Path) -> list[dict[str, str]]:
    with (out / "trials.csv").open() as file:
        return list(csv.DictReader(file))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"sedes": [0]}, "unknown sweep key"),
        ({"test": {"scenarios": ["moon"]}}, "unknown test.scenarios ['moon']"),
        ({"overrides": {"timestep": 5}}, "unknown config key"),
        ({"configs": ["missing.yaml"]}, "no such config file"),
        ({"baseline": "lqr"}, "unknown policy"),
        ({"metric": "rmse"}, "metric must be one of ['position_rmse'"),
    ],
)
def test_a_bad_sweep_file_is_refused_before_anything_runs(
    tmp_path: Path, change: dict[str, Any], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_sweep(tmp_path, [0], **change)
    assert sweep_main(["--config", str(path), "--out", str(tmp_path / "out")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_an_unreachable_cluster_or_a_bad_study_is_refused_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_sweep(tmp_path, [0])
    assert (
        sweep_main(["--config", str(path), "--out", str(tmp_path / "out"), "--address", "127.0.0.1:9"]) == 2
    )
    assert "cannot reach a Ray cluster at 127.0.0.1:9" in capsys.readouterr().err
    assert sweep_main(["--config", str(path), "--out", str(tmp_path / "out"), "--resume"]) == 2
    assert "no sweep to resume" in capsys.readouterr().err
    for args, message in [
        (["--scenario", "moon"], "unknown scenario 'moon'"),
        (["--scenario", "paper", "--controller", "lqr"], "unknown controller 'lqr'"),
        (["--scenario", "paper", "--trials", "0"], "trials must be a whole number >= 1"),
        (["--scenario", "paper", "--address", "127.0.0.1:9"], "cannot reach a Ray cluster"),
    ]:
        assert (
            tune_main([*args, "--study-dir", str(tmp_path / "study"), "--out", str(tmp_path / "tuned")]) == 2
        )
        assert message in capsys.readouterr().err
    assert not (tmp_path / "study").exists() and not (tmp_path / "tuned").exists()


@pytest.fixture(scope="module")
def finished_sweep(local_ray: None, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A finished two-seed sweep with a failing config: its sweep file and its output directory."""
    directory = tmp_path_factory.mktemp("sweep")
    path = write_sweep(directory, [0, 1], failing=True)
    out = directory / "out"
    assert sweep_main(["--config", str(path), "--out", str(out)]) == 0
    return path, out


def test_a_two_seed_sweep_with_a_failing_trial_gives_the_table_and_the_error(
    finished_sweep: tuple[Path, Path],
) -> None:
    path, out = finished_sweep
    trials = {(row["config"], row["seed"]): row for row in read_trials(out)}
    assert set(trials) == {
        ("residual_ppo", "0"),
        ("residual_ppo", "1"),
        ("diverging", "0"),
        ("diverging", "1"),
    }
    for seed in ("0", "1"):
        assert trials["residual_ppo", seed]["status"] == "done"
        assert float(trials["residual_ppo", seed]["final/randomized/settled_rmse"]) > 0
        assert trials["diverging", seed]["status"] == "error"
        assert trials["diverging", seed]["error"]
    summary = json.loads((out / "summary.json").read_text())
    rows = {(c["config"], c["model"]): c for c in summary["comparisons"]}
    final = rows["residual_ppo", "final"]
    assert final["runs"] == 2 and final["failed"] == 0 and 0.0 <= final["improvement"] <= 1.0
    scores = [float(trials["residual_ppo", s]["final/randomized/settled_rmse"]) for s in ("0", "1")]
    assert final["mean"] == pytest.approx(sum(scores) / 2)
    assert rows["diverging", "final"]["runs"] == 0 and rows["diverging", "final"]["failed"] == 2
    assert "| residual_ppo | final | randomized | 2 | 0 |" in (out / "results.md").read_text()
    # TensorBoard logs and the Tune checkpoints of every trial
    assert len(list((out / "tune").glob("residual_ppo_s*/run/tb/*"))) == 2
    assert list((out / "tune").glob("residual_ppo_s0_*/checkpoint_*"))
    # a fresh sweep into the same directory is refused
    assert sweep_main(["--config", str(path), "--out", str(out)]) == 2


def test_a_finished_sweep_is_scored_again_without_training(
    finished_sweep: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from agents import load_policy

    path, finished = finished_sweep
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    before = read_trials(out)
    models = {p.stat().st_mtime_ns for p in (out / "tune").glob("*/run/*_model.zip")}
    # the same test seeds with the same code: the same scores, bit for bit; the failures kept
    assert sweep_main(["--config", str(path), "--out", str(out), "--rescore"]) == 0
    assert read_trials(out) == before
    assert {p.stat().st_mtime_ns for p in (out / "tune").glob("*/run/*_model.zip")} == models
    assert "| residual_ppo | final | randomized | 2 | 0 |" in capsys.readouterr().out
    # other test seeds: each score is the evaluation of that model on them
    other = write_sweep(
        tmp_path,
        [0, 1],
        failing=True,
        test={"scenarios": ["randomized"], "seeds": [10007], "env": {"duration": 6.0}},
    )
    assert sweep_main(["--config", str(other), "--out", str(out), "--rescore"]) == 0
    trials = {(row["config"], row["seed"]): row for row in read_trials(out)}
    assert trials["diverging", "0"]["status"] == "error" and trials["diverging", "0"]["error"]
    for seed in (0, 1):
        (run,) = (out / "tune").glob(f"residual_ppo_s{seed}_*/run")
        for model in ("final", "best"):
            result = evaluate(
                partial(load_policy, run / f"{model}_model.zip"), "randomized", [10007], {"duration": 6.0}
            )
            score = float(trials["residual_ppo", str(seed)][f"{model}/randomized/settled_rmse"])
            assert score == result.summary["settled_rmse"]["mean"]
    assert json.loads((out / "summary.json").read_text())["settings"]["test"]["seeds"] == [10007]
    # a sweep of other seeds, or no finished sweep at all, is refused
    assert sweep_main(["--config", str(write_sweep(tmp_path, [0])), "--out", str(out), "--rescore"]) == 2
    assert "other configs or seeds" in capsys.readouterr().err
    assert sweep_main(["--config", str(path), "--out", str(tmp_path / "none"), "--rescore"]) == 2
    assert "no finished sweep" in capsys.readouterr().err
    # a finished trial whose directory is gone, too
    (gone,) = (out / "tune").glob("residual_ppo_s1_*/params.json")
    gone.unlink()
    assert sweep_main(["--config", str(path), "--out", str(out), "--rescore"]) == 2
    assert "no trial of residual_ppo seed 1" in capsys.readouterr().err


def _finished_trials(out: Path) -> list[Path]:
    """The result files of the trials that have reported their test scores."""
    return [path for path in (out / "tune").glob("*/result.json") if '"scores": true' in path.read_text()]


def _checkpointed_trials(out: Path) -> list[Path]:
    """The directories of the trials that have reported a checkpoint."""
    return sorted({path.parent for path in (out / "tune").glob("*/checkpoint_*")})


def _reported_steps(trial: Path) -> list[int]:
    return [json.loads(line)["timesteps"] for line in (trial / "result.json").read_text().splitlines()]


def test_an_interrupted_sweep_resumes_without_redoing_finished_trials(
    local_ray: None, tmp_path: Path
) -> None:
    path = write_sweep(tmp_path, [0, 1], overrides={**TINY, "timesteps": 320})
    out = tmp_path / "out"
    command = [
        sys.executable,
        "-m",
        "train.sweep",
        "--config",
        str(path),
        "--out",
        str(out),
        "--num-cpus",
        "1",
    ]
    process = subprocess.Popen(
        command, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 300
        # Ctrl-C once the first trial has finished and the second has checkpointed
        while len(_checkpointed_trials(out)) < 2 and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert process.poll() is None, "the sweep ended before it could be interrupted"
        assert len(_finished_trials(out)) == 1, "no trial finished in time"
        process.send_signal(signal.SIGINT)  # Ctrl-C
        assert process.wait(timeout=120) == 130
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)  # the driver and the local Ray it started
    (finished,) = _finished_trials(out)
    (interrupted,) = [trial for trial in _checkpointed_trials(out) if trial != finished.parent]
    before = finished.read_text()
    assert [row["status"] for row in read_trials(out)] == ["done", "unfinished"]
    assert sweep_main(["--config", str(path), "--out", str(out), "--resume"]) == 0
    assert finished.read_text() == before  # the finished trial was not run again
    # The interrupted one went on from its last checkpoint, not from the start. A report whose
    # checkpoint Tune had not committed when the sweep was interrupted is made again on resume:
    # that one, at most, comes twice, one after the other.
    steps = _reported_steps(interrupted)
    assert steps[-1] == 320 and len(steps) - len(set(steps)) <= 1
    assert all(later >= earlier for earlier, later in itertools.pairwise(steps))
    trials = read_trials(out)
    assert [row["status"] for row in trials] == ["done", "done"]
    assert all(math.isfinite(float(row["best/randomized/position_rmse"])) for row in trials)
    assert load_sweep(path).seeds == [0, 1]


def test_a_short_tuning_study_writes_options_that_beat_or_equal_the_default(
    local_ray: None, tmp_path: Path
) -> None:
    seeds, env = [30000], {"duration": 6.0}
    kwargs: dict[str, Any] = {"seeds": seeds, "env_kwargs": env, "out": tmp_path / "tuned", "verbose": 0}
    record = run_study("nnasmc", "paper", trials=5, study_dir=tmp_path / "study", **kwargs)
    options = read_options(tmp_path / "tuned" / "nnasmc_paper.yaml")
    assert record == read_record(tmp_path / "tuned" / "nnasmc_paper.json") and record.options == options
    with (tmp_path / "study" / "nnasmc_paper" / "trials.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert len(rows) == 5
    first = {key: rows[0][key] for key in default_point("nnasmc")}
    assert first == {key: str(value) for key, value in default_point("nnasmc").items()}
    # the record's numbers are the evaluation's
    result = evaluate(lambda e: baselines.make("nnasmc", e, **options), "paper", seeds, env).summary
    for name in ("settled_rmse", "control_energy", "chattering"):
        assert record.tuned[name] == pytest.approx(result[name]["mean"], rel=1e-12)
        assert record.tuned[name] <= record.default[name] * (1 + 1e-12)
    # resuming a finished study runs nothing more
    again = run_study("nnasmc", "paper", trials=5, study_dir=tmp_path / "study", resume=True, **kwargs)
    assert again == record
    with pytest.raises(ValueError, match="already holds a study"):
        run_study("nnasmc", "paper", trials=5, study_dir=tmp_path / "study", **kwargs)


def test_a_study_of_a_comparator_searches_its_beliefs_within_the_preset_s_ranges(
    local_ray: None, tmp_path: Path
) -> None:
    seeds, env = [30000], {"duration": 3.0}
    kwargs: dict[str, Any] = {"seeds": seeds, "env_kwargs": env, "out": tmp_path / "tuned", "verbose": 0}
    run_study("adrc", "paper_s2r", trials=4, study_dir=tmp_path / "study", **kwargs)
    with (tmp_path / "study" / "adrc_paper_s2r" / "trials.csv").open() as file:
        rows = list(csv.DictReader(file))
    assert len(rows) == 4 and {"model_delay", "model_latency", "model_time_constant"} <= set(rows[0])
    for row in rows:
        assert row["model_delay"] in ("0.0", "0.01") and 0.0 <= float(row["model_time_constant"]) <= 0.03
    assert len({row["model_coulomb_friction"] for row in rows}) > 1


def test_the_shipped_sweep_file_loads() -> None:
    sweep = load_sweep(ROOT / "train" / "configs" / "sweeps" / "residual_seeds.yaml")
    assert list(sweep.training) == ["residual_ppo", "residual_sac"] and sweep.seeds == [0, 1, 2, 3, 4]
    assert sweep.test.seeds == list(range(10_000, 10_100)) and sweep.baseline == "best:randomized"
