from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from agents import load_policy
from train.train import TrainConfig, load_config, main, train

CONFIGS = Path(__file__).resolve().parents[1] / "train" / "configs"
NAMES = ["residual_sac", "sac", "residual_td3", "td3", "residual_ppo", "ppo"]


def quick(name: str, timesteps: int = 300, **changes: Any) -> TrainConfig:
    """A shipped config cut down to a smoke run: tiny nets, short episodes, frequent evaluation."""
    values = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
    values["timesteps"] = timesteps
    values["env"]["duration"] = 1.0
    values["evaluation"] = {"every": 150, "episodes": 2, "env": {"scenario": "randomized", "duration": 1.0}}
    values["checkpoint"] = {"every": 150, "save_replay_buffer": values["algorithm"] != "ppo"}
    hyper = values["hyperparameters"]
    hyper["policy_kwargs"]["net_arch"] = [16, 16]
    if values["algorithm"] == "ppo":
        hyper.update(n_steps=32, batch_size=32, n_epochs=2)
    else:
        hyper.update(learning_starts=50, buffer_size=1000, batch_size=32)
    values.update(changes)
    return TrainConfig.from_dict(values)


def test_every_shipped_config_loads() -> None:
    for name in NAMES:
        config = load_config(CONFIGS / f"{name}.yaml")
        assert config.name == name
        assert (config.residual is not None) == name.startswith("residual_")
        assert config.zero_init == name.startswith("residual_")
        assert config.env["scenario"] == "randomized"


@pytest.mark.parametrize("name", NAMES)
def test_smoke_training_gives_a_loadable_model(name: str, tmp_path: Path) -> None:
    model = train(quick(name), tmp_path, progress_bar=False)
    assert model.num_timesteps >= 300
    with (tmp_path / "evaluations.csv").open() as file:
        rows = list(csv.DictReader(file))
    steps = [int(row["timesteps"]) for row in rows]
    assert steps[0] == 0 and steps[-1] == model.num_timesteps and len(steps) >= 3
    assert steps == sorted(steps) and 150 <= steps[1] < 300
    best = min(rows, key=lambda row: float(row["position_rmse"]))
    assert all(np.isfinite(float(row["position_rmse"])) for row in rows)
    assert list((tmp_path / "checkpoints").glob("rl_model_*_steps.zip"))
    assert list((tmp_path / "tb").iterdir())
    for model_name in ("final_model", "best_model"):
        policy = load_policy(tmp_path / f"{model_name}.zip")
        obs = np.zeros((2, 15), np.float32)
        action, _ = policy.predict(obs, episode_start=np.ones(2, bool))
        assert action.shape == (2, 4) and np.all(np.abs(action) <= 1.0)
    assert float(best["position_rmse"]) == min(float(row["position_rmse"]) for row in rows)


def test_resumed_run_continues_the_step_count(tmp_path: Path) -> None:
    config = quick("residual_sac", timesteps=300)
    train(config, tmp_path, progress_bar=False)
    checkpoint = tmp_path / "checkpoints" / "rl_model_150_steps.zip"
    assert (tmp_path / "checkpoints" / "rl_model_replay_buffer_150_steps.pkl").is_file()
    resumed = train(quick("residual_sac", timesteps=450), tmp_path, resume=checkpoint, progress_bar=False)
    assert resumed.num_timesteps == 450
    assert resumed.replay_buffer.size() >= 150
    with (tmp_path / "evaluations.csv").open() as file:
        steps = [int(row["timesteps"]) for row in csv.DictReader(file)]
    assert steps == [0, 150, 300, 300, 450]


def test_resume_needs_steps_left(tmp_path: Path) -> None:
    train(quick("sac", timesteps=150), tmp_path, progress_bar=False)
    with pytest.raises(ValueError, match="not below timesteps=150"):
        train(quick("sac", timesteps=150), tmp_path, resume=tmp_path / "final_model.zip", progress_bar=False)


def test_same_seed_gives_the_same_model(tmp_path: Path) -> None:
    params = []
    for run in ("a", "b"):
        model = train(quick("residual_sac", timesteps=150, seed=3), tmp_path / run, progress_bar=False)
        params.append({k: v.clone() for k, v in model.policy.state_dict().items()})
    assert params[0].keys() == params[1].keys()
    for key in params[0]:
        assert bool((params[0][key] == params[1][key]).all()), key


@pytest.mark.parametrize(("name", "n_envs"), [("residual_ppo", 4), ("residual_sac", 2), ("ppo", 3)])
def test_native_and_dummy_vec_envs_train_the_same_model(name: str, n_envs: int, tmp_path: Path) -> None:
    runs, kinds = {}, {}
    for vec_env in ("native", "dummy"):
        config = quick(name, timesteps=384, n_envs=n_envs, vec_env=vec_env)
        model = train(config, tmp_path / vec_env, progress_bar=False)
        runs[vec_env] = model.policy.state_dict(), model.get_vec_normalize_env()
        kinds[vec_env] = type(model.env.unwrapped).__name__, model.env.num_envs
    assert kinds == {"native": ("NativeVecEnv", n_envs), "dummy": ("DummyVecEnv", n_envs)}
    (native, native_norm), (dummy, dummy_norm) = runs["native"], runs["dummy"]
    for key in dummy:
        assert bool((native[key] == dummy[key]).all()), key
    if dummy_norm is not None:
        np.testing.assert_array_equal(native_norm.obs_rms.mean, dummy_norm.obs_rms.mean)
    logs = [(tmp_path / run / "evaluations.csv").read_text() for run in ("native", "dummy")]
    assert logs[0] == logs[1]


def test_an_unknown_vec_env_is_refused() -> None:
    with pytest.raises(ValueError, match=r"vec_env must be one of \['native', 'dummy'\], got 'subproc'"):
        quick("residual_sac", vec_env="subproc")


def test_main_trains_from_a_yaml_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "tiny.yaml"
    values = yaml.safe_load((CONFIGS / "sac.yaml").read_text())
    values.update(evaluation={"every": 100, "episodes": 1, "env": {"scenario": "paper", "duration": 0.5}})
    values["hyperparameters"].update(learning_starts=50, buffer_size=500, batch_size=16)
    config.write_text(yaml.safe_dump(values))
    out = tmp_path / "run"
    assert (
        main(
            [
                "--config",
                str(config),
                "--timesteps",
                "120",
                "--seed",
                "4",
                "--out",
                str(out),
                "--no-progress-bar",
            ]
        )
        == 0
    )
    assert load_policy(out / "final_model").model.num_timesteps == 120
    assert "final_model.zip" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["--config", str(config), "--out", str(out), "--no-progress-bar"])
    assert "already holds a run" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"colour": "red"}, "unknown config key.*colour"),
        ({"algorithm": "a2c"}, "unknown algorithm 'a2c'"),
        ({"env": {"scenario": "moon"}}, "unknown scenario 'moon'"),
        ({"env": {"scenario": "paper", "gravity": 1}}, "gravity"),
        ({"hyperparameters": {"learning_rat": 0.1}}, "learning_rat"),
        ({"residual": {"base": "nnasmc", "scal": 0.2}}, "scal"),
        ({"residual": {"base": "nnasmc", "scale": 0.0}}, "scale"),
        ({"evaluation": {"every": 0}}, "evaluation.every"),
        ({"evaluation": {"env": {"scenario": "moon"}}}, "unknown scenario 'moon'"),
        ({"checkpoint": {"often": 1}}, "often"),
        ({"timesteps": -5}, "timesteps"),
    ],
)
def test_a_bad_config_fails_before_training(
    change: dict[str, Any], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    values = yaml.safe_load((CONFIGS / "residual_sac.yaml").read_text())
    values.update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(values))
    with pytest.raises(ValueError, match=message):
        load_config(path)
    out = tmp_path / "never"
    with pytest.raises(SystemExit):
        main(["--config", str(path), "--out", str(out)])
    assert "bad.yaml" in capsys.readouterr().err
    assert not out.exists()


def test_missing_config_or_checkpoint_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(FileNotFoundError, match=r"nope\.yaml"):
        load_config(tmp_path / "nope.yaml")
    with pytest.raises(SystemExit):
        main(
            [
                "--config",
                str(CONFIGS / "sac.yaml"),
                "--out",
                str(tmp_path),
                "--resume",
                str(tmp_path / "c.zip"),
            ]
        )
    assert "no such checkpoint" in capsys.readouterr().err
