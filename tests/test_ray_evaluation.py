"""``mecanum-eval --ray``: the same files as the in-process run, and names fit for a worker."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from train.evaluate import main as evaluate_main
from train.ray_evaluation import worker_spec

ROOT = Path(__file__).resolve().parents[1]
MODEL = "agents/pretrained/residual_ppo.zip"


def test_a_worker_gets_absolute_file_names_and_the_other_names_as_given(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(ROOT)
    assert worker_spec(MODEL) == str(ROOT / MODEL)
    options = "train/configs/tuned/smc_paper.yaml"
    assert worker_spec(f"smc:{options}") == f"smc:{ROOT / options}"
    for name in ("smc", "smc:tuned", "best", "best:randomized_s2r", "missing.zip"):
        assert worker_spec(name) == name


def test_ray_options_without_ray_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = evaluate_main(["--policy", "pid", "--address", "127.0.0.1:9", "--out", str(tmp_path / "e")])
    assert status == 2
    assert "--address and --num-cpus need --ray" in capsys.readouterr().err
    assert not (tmp_path / "e").exists()


@pytest.mark.slow
def test_the_ray_run_writes_the_files_of_the_in_process_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import ray

    monkeypatch.chdir(ROOT)  # the names as a user in the repository gives them
    common = [
        "--policy", "pid", "smc:train/configs/tuned/smc_randomized_s2r.yaml", "best:randomized_s2r", MODEL,
        "--scenario", "paper", "randomized_s2r", "--seeds", "10000-10001", "--duration", "2",
    ]  # fmt: skip
    try:
        assert evaluate_main([*common, "--out", str(tmp_path / "here")]) == 0
        assert evaluate_main([*common, "--ray", "--num-cpus", "2", "--out", str(tmp_path / "ray")]) == 0
    finally:
        ray.shutdown()
    here, there = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("here", "ray"))
    assert list(here["results"]) == list(there["results"]) and len(here["results"]) == 4
    assert here == there  # every policy, scenario and metric, and the settings
    episodes = [(tmp_path / d / "episodes.csv").read_text() for d in ("here", "ray")]
    assert episodes[0] == episodes[1] and episodes[0].count("\n") == 1 + 4 * 2 * 2
