from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from stable_baselines3.common.vec_env import VecNormalize

from agents import load_policy
from agents.algorithms import make_model
from agents.policy import PolicySpec, make_env, make_training_envs
from agents.residual import ResidualSpec
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.evaluation.metrics import EpisodeRecorder, aggregate_metrics, episode_metrics
from train.train import LOGGED_METRICS, TrainConfig, evaluate_model, load_config, main, train

CONFIGS = Path(__file__).resolve().parents[1] / "train" / "configs"
NAMES = [
    "residual_sac", "sac", "residual_td3", "td3", "residual_ppo", "ppo", "residual_ppo_s2r",
    "residual_ppo_s2r_tuned",
]  # fmt: skip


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


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"residual": None}, "training_reward needs a residual"),
        ({"training_reward": {"position_scale": -1.0}}, "training_reward.position_scale must be > 0"),
        ({"training_reward": {"sigma": 1.0}}, "unknown training_reward key"),
        ({"training_reward": 3}, "training_reward must be a mapping"),
    ],
)
def test_a_bad_training_reward_is_refused(changes: dict[str, Any], message: str) -> None:
    values = yaml.safe_load((CONFIGS / "residual_ppo_s2r.yaml").read_text())
    values.update(changes)
    with pytest.raises(ValueError, match=message):
        TrainConfig.from_dict(values)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.slow
def test_smoke_training_gives_a_loadable_model(name: str, tmp_path: Path) -> None:
    model = train(quick(name), tmp_path, progress_bar=False)
    assert model.num_timesteps >= 300
    with (tmp_path / "evaluations.csv").open() as file:
        rows = list(csv.DictReader(file))
    steps = [int(row["timesteps"]) for row in rows]
    assert steps[0] == 0 and steps[-1] == model.num_timesteps and len(steps) >= 3
    assert steps == sorted(steps) and 150 <= steps[1] < 300
    assert all(np.isfinite(float(row["position_rmse"])) for row in rows)
    assert list((tmp_path / "checkpoints").glob("rl_model_*_steps.zip"))
    assert list((tmp_path / "tb").iterdir())
    for model_name in ("final_model", "best_model"):
        policy = load_policy(tmp_path / f"{model_name}.zip")
        obs = np.zeros((2, 15), np.float32)
        action, _ = policy.predict(obs, episode_start=np.ones(2, bool))
        assert action.shape == (2, 4) and np.all(np.abs(action) <= 1.0)
    # best_model.zip, evaluated again on the evaluation seeds, scores the best logged evaluation.
    config = quick(name)
    env = config.evaluation_env
    result = evaluate(
        lambda vec_env: load_policy(tmp_path / "best_model.zip", vec_env),
        env.pop("scenario"),
        [config.evaluation.seed + i for i in range(config.evaluation.episodes)],
        env,
    )
    errors = [float(row["position_rmse"]) for row in rows]
    assert result.summary["position_rmse"]["mean"] == min(errors)


@pytest.mark.slow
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


@pytest.mark.slow
def test_resume_needs_steps_left(tmp_path: Path) -> None:
    train(quick("sac", timesteps=150), tmp_path, progress_bar=False)
    with pytest.raises(ValueError, match="not below timesteps=150"):
        train(quick("sac", timesteps=150), tmp_path, resume=tmp_path / "final_model.zip", progress_bar=False)


@pytest.mark.slow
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


@pytest.mark.slow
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
    assert main(["--config", str(config), "--out", str(out), "--no-progress-bar"]) == 2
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
        ({"residual": {"base": "nnasmcc"}}, r"residual\.base must be one of the controllers.*'nnasmcc'"),
        ({"residual": {"base": "smc", "base_options": {"sgn": "sat", "lamda": 1}}}, "base_options.*lamda"),
        ({"residual": {"base": "smc", "base_options": {"sgn": "bad"}}}, "base_options.*sgn"),
        ({"hyperparameters": {"policy_kwargs": {"net_arc": [8]}}}, "policy_kwargs.*net_arc"),
        ({"env": {"scenario": "missing.yaml"}}, "no such scenario file"),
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
    assert main(["--config", str(path), "--out", str(out)]) == 2
    error = capsys.readouterr().err
    assert error.startswith("mecanum-train: error: ") and "bad.yaml" in error and error.count("\n") == 1
    assert not out.exists()


def test_yaml_that_does_not_parse_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nalgorithm: [sac\n")
    with pytest.raises(ValueError, match=r"broken\.yaml is not valid YAML"):
        load_config(path)
    assert main(["--config", str(path), "--out", str(tmp_path / "never")]) == 2
    assert "not valid YAML" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_a_scenario_file_in_the_config_is_read_into_it(tmp_path: Path) -> None:
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "slow.yaml").write_text("base: paper\ntorque_limit: 12.5\n")
    values = yaml.safe_load((CONFIGS / "residual_ppo.yaml").read_text())
    values["env"]["scenario"] = "scenarios/slow.yaml"
    values["evaluation"]["env"] = {"scenario": "scenarios/slow.yaml", "duration": 2.0}
    path = tmp_path / "with_file.yaml"
    path.write_text(yaml.safe_dump(values))
    config = load_config(path)
    assert config.env["scenario"] == {"base": "paper", "torque_limit": 12.5}
    assert config.evaluation_env["scenario"] == {"base": "paper", "torque_limit": 12.5}
    assert config.policy_spec().env["scenario"]["torque_limit"] == 12.5
    (tmp_path / "scenarios" / "slow.yaml").write_text("base: paper\ntorque_limt: 12.5\n")
    with pytest.raises(ValueError, match=r"slow\.yaml.*torque_limt"):
        load_config(path)


def test_a_corrupt_checkpoint_is_refused_before_anything_is_created(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    checkpoint = tmp_path / "rl_model_100_steps.zip"
    checkpoint.write_bytes(b"PK\x03\x04 not really a zip")
    out = tmp_path / "run"
    args = ["--config", str(CONFIGS / "sac.yaml"), "--out", str(out), "--resume", str(checkpoint)]
    assert main(args) == 2
    error = capsys.readouterr().err
    assert error.startswith("mecanum-train: error: cannot load checkpoint") and error.count("\n") == 1
    assert not out.exists()


def test_missing_config_or_checkpoint_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(FileNotFoundError, match=r"nope\.yaml"):
        load_config(tmp_path / "nope.yaml")
    args = [
        "--config",
        str(CONFIGS / "sac.yaml"),
        "--out",
        str(tmp_path),
        "--resume",
        str(tmp_path / "c.zip"),
    ]
    assert main(args) == 2
    assert "no such checkpoint" in capsys.readouterr().err


def sequential_evaluation(
    model: Any, residual: ResidualSpec, env_kwargs: dict[str, Any], seeds: list[int]
) -> tuple[dict[str, float], list[bool]]:
    """The periodic evaluation computed another way: one ``ResidualWrapper`` env per seed, the envs
    stepped one after the other, the residuals from SB3's ``model.predict`` on the batch of their
    observations (normalised by the model's VecNormalize), each episode scored from its infos.

    The network is called on every env's row until the last episode ends (an ended env's last
    observation stands in), as the batched evaluation calls it on all its rows.

    :returns: the means of :data:`LOGGED_METRICS` and whether each episode terminated.
    """
    envs = [make_env(env_kwargs, residual) for _ in seeds]
    recorders = [EpisodeRecorder() for _ in seeds]
    observations = []
    for env, recorder, seed in zip(envs, recorders, seeds, strict=True):
        obs, info = env.reset(seed=seed)
        recorder.add(info)
        observations.append(obs)
    normalize = model.get_vec_normalize_env()
    while not all(recorder.ended for recorder in recorders):
        batch = np.stack(observations)
        if normalize is not None:
            batch = normalize.normalize_obs(batch)
        residuals, _ = model.predict(batch, deterministic=True)
        for i, (env, recorder) in enumerate(zip(envs, recorders, strict=True)):
            if not recorder.ended:
                observations[i], _, _, truncated, info = env.step(residuals[i])
                recorder.add(info, truncated=truncated)
    limit = envs[0].unwrapped.torque_limit
    episodes = [episode_metrics(recorder, torque_limit=limit) for recorder in recorders]
    summary = aggregate_metrics(episodes)
    return {name: summary[name]["mean"] for name in LOGGED_METRICS}, [bool(m["terminated"]) for m in episodes]


@pytest.mark.parametrize("algorithm", ["ppo", "sac", "td3"])
def test_periodic_evaluation_equals_envs_stepped_one_after_the_other(algorithm: str) -> None:
    residual = ResidualSpec(base="nnasmc", scale=0.2, observe_base=True)
    # Random starts up to 0.42 m off the path against a 0.15 m bound: some episodes terminate
    # (at the first step or later) while the others run to their end.
    env_kwargs = {"scenario": "randomized", "duration": 2.0, "error_bound": 0.15}
    seeds = [3, 6, 7, 8, 14, 19]
    venv = make_training_envs(env_kwargs, residual, 2, seed=0)
    if algorithm == "ppo":  # normalised observations, with statistics far from the identity
        venv = VecNormalize(venv, norm_obs=True, norm_reward=False)
        rng = np.random.default_rng(0)
        venv.obs_rms.mean = rng.normal(size=19)
        venv.obs_rms.var = rng.uniform(0.5, 2.0, size=19)
    model = make_model(algorithm, venv, {"policy_kwargs": {"net_arch": [16, 16]}}, seed=0)
    model.policy.set_training_mode(True)  # as training leaves it between evaluations
    spec = PolicySpec(algorithm, env_kwargs, residual, observation_shape=(19,))
    got = evaluate_model(model, spec, env_kwargs, seeds)
    expected, terminated = sequential_evaluation(model, residual, env_kwargs, seeds)
    assert got == expected
    assert any(terminated) and not all(terminated)
    assert got["control_energy"] > 0.0
