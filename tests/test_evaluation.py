"""The batched evaluation against single envs stepped seed by seed, and its input checks."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from conftest import record_episode
from numpy.typing import NDArray

from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.interface import ControlInterface
from mecanum_gym.envs.observation import decode
from mecanum_gym.evaluation.episodes import check_seeds, evaluate
from mecanum_gym.evaluation.metrics import RECORD_FIELDS, EpisodeRecorder, episode_metrics
from mecanum_gym.scenario.robot import inverse_kinematics_matrix
from train.cli import parse_seeds
from train.evaluate import main as evaluate_main


class IntegratingWheelLoop:
    """A kinematic P outer loop and a PI wheel-speed loop, batched; its integrators are its memory."""

    def __init__(self, env: ControlInterface, gain: float = 3.0, integral_gain: float = 2.0) -> None:
        self.jacobian = inverse_kinematics_matrix(env.nominal_robot)
        self.torque_limit = env.torque_limit
        self.dt = env.control_period
        self.gain = gain
        self.integral_gain = integral_gain
        self.integral: NDArray[np.float64] | None = None
        self.starts: list[NDArray[np.bool_]] = []

    def predict(
        self,
        observation: NDArray[np.float32],
        state: Any = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        d = decode(observation)
        if self.integral is None or self.integral.shape[0] != len(d.heading):
            self.integral = np.zeros((len(d.heading), 4))
        if episode_start is not None:
            self.starts.append(np.array(episode_start))
            self.integral[np.asarray(episode_start)] = 0.0
        c, s = np.cos(d.heading), np.sin(d.heading)
        world = d.ref_velocity + 2.0 * d.pose_error
        body = np.stack(
            [c * world[:, 0] + s * world[:, 1], -s * world[:, 0] + c * world[:, 1], world[:, 2]], 1
        )
        speed_error = body @ self.jacobian.T - d.wheel_speeds
        self.integral += speed_error * self.dt
        torque = self.gain * speed_error + self.integral_gain * self.integral
        return (torque / self.torque_limit).astype(np.float32), state


def single_env_episode(
    seed: int, scenario: str, env_kwargs: dict[str, Any]
) -> tuple[EpisodeRecorder, MecanumTrackEnv]:
    env = MecanumTrackEnv(scenario=scenario, **env_kwargs)
    return record_episode(env, IntegratingWheelLoop(env), seed), env


# A tight error bound makes some of these episodes terminate early (their random start is up to
# 0.42 m off the path), at the first step or later, so that rows of different lengths are covered.
ENV_KWARGS = {"duration": 2.0, "error_bound": 0.15}
SEEDS = [3, 6, 7, 8, 14, 19]


def test_vector_evaluation_equals_single_envs_seed_by_seed() -> None:
    result = evaluate(IntegratingWheelLoop, "randomized", SEEDS, ENV_KWARGS, keep_records=True)
    assert result.seeds == tuple(SEEDS)
    lengths = []
    for i, seed in enumerate(SEEDS):
        recorder, env = single_env_episode(seed, "randomized", ENV_KWARGS)
        lengths.append(len(recorder))
        expected = recorder.arrays()
        got = result.episode_records(i)
        assert got["terminated"] == expected["terminated"]
        for key in RECORD_FIELDS:
            np.testing.assert_array_equal(got[key], expected[key], err_msg=f"seed {seed}, {key}")
        np.testing.assert_equal(result.episodes[i], episode_metrics(recorder, torque_limit=env.torque_limit))
        assert result.robots[i] == env.sim.robots[0]
    assert len(set(lengths)) > 1, "the test needs episodes of different lengths"
    assert min(lengths) == 2 and max(lengths) == 201 and len(set(lengths)) == 3
    terminated = [m["terminated"] for m in result.episodes]
    assert 0 < sum(terminated) < len(SEEDS)
    assert result.summary["terminated"]["mean"] == pytest.approx(sum(terminated) / len(SEEDS))


def test_the_result_keeps_what_each_episode_drew_as_the_single_env_draws_it() -> None:
    """Each episode's drawn actuator, sensors and robot are those the single env draws for its seed."""
    seeds = [3, 4, 5, 6]
    result = evaluate(IntegratingWheelLoop, "randomized_s2r", seeds, {"duration": 0.05})
    assert len(result.draws) == len(seeds) and result.robots == tuple(d.robot for d in result.draws)
    for seed, draw in zip(seeds, result.draws, strict=True):
        env = MecanumTrackEnv(scenario="randomized_s2r", duration=0.05)
        env.reset(seed=seed)
        alone = env.sim.draws[0]
        assert alone is not None
        assert (draw.actuator, draw.sensors, draw.robot) == (alone.actuator, alone.sensors, alone.robot)
    assert len({d.actuator.delay for d in result.draws}) == len(seeds), "the seeds must draw apart"


def test_episode_start_and_no_record_past_the_end() -> None:
    policy_holder: list[IntegratingWheelLoop] = []

    def build(env: ControlInterface) -> IntegratingWheelLoop:
        policy_holder.append(IntegratingWheelLoop(env))
        return policy_holder[0]

    result = evaluate(build, "randomized", SEEDS, ENV_KWARGS, keep_records=True)
    starts = policy_holder[0].starts
    assert starts[0].all() and not starts[1].any()
    records = result.records
    assert records is not None
    for i, length in enumerate(records["length"]):
        # Nothing is written after an episode's end (the vector env autoresets that row).
        assert np.all(records["time"][i, length:] == 0.0)
        assert records["time"][i, length - 1] == pytest.approx((length - 1) * 0.01)
        if records["terminated"][i]:
            # The row restarts one step after it ends, and its policy memory is then cleared.
            assert starts[length][i]


def test_scripted_and_learned_policies_face_the_same_episodes() -> None:
    from stable_baselines3 import PPO

    env = MecanumTrackEnv(scenario="randomized", duration=1.0)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu")
    seeds = [3, 9, 14]
    learned = evaluate(model, "randomized", seeds, {"duration": 1.0}, deterministic=False, keep_records=True)
    scripted = evaluate(IntegratingWheelLoop, "randomized", seeds, {"duration": 1.0}, keep_records=True)
    assert learned.robots == scripted.robots
    assert len(set(learned.robots)) == len(seeds)
    a, b = learned.records, scripted.records
    assert a is not None and b is not None
    for i in range(len(seeds)):
        n = min(a["length"][i], b["length"][i])
        for key in ("time", "reference", "disturbance"):
            np.testing.assert_array_equal(a[key][i, :n], b[key][i, :n], err_msg=key)
        np.testing.assert_array_equal(a["pose"][i, 0], b["pose"][i, 0])
    assert not np.array_equal(a["torque"], b["torque"])


def test_same_seeds_give_identical_results() -> None:
    first = evaluate(IntegratingWheelLoop, "randomized", [1, 2], {"duration": 1.0})
    second = evaluate(IntegratingWheelLoop, "randomized", [1, 2], {"duration": 1.0})
    np.testing.assert_equal(first.episodes, second.episodes)
    other = evaluate(IntegratingWheelLoop, "randomized", [1, 3], {"duration": 1.0})
    np.testing.assert_equal(first.episodes[0], other.episodes[0])
    assert first.episodes[1]["position_rmse"] != other.episodes[1]["position_rmse"]


def test_summary_and_options_reach_the_metrics() -> None:
    result = evaluate(
        IntegratingWheelLoop, "paper", [0], {"duration": 3.0}, settle_time=1.0, disturbance_window=(2.0, 3.0)
    )
    assert result.scenario.duration == 3.0
    records = evaluate(IntegratingWheelLoop, "paper", [0], {"duration": 3.0}, keep_records=True)
    expected = episode_metrics(
        records.episode_records(0), settle_time=1.0, disturbance_window=(2.0, 3.0), torque_limit=30.0
    )
    np.testing.assert_equal(result.episodes[0], expected)
    assert result.summary["position_rmse"]["mean"] == expected["position_rmse"]
    assert result.summary["position_rmse"]["n"] == 1 and math.isnan(result.summary["position_rmse"]["ci95"])
    assert result.records is None
    with pytest.raises(ValueError, match="keep_records"):
        result.episode_records(0)


@pytest.mark.parametrize(
    ("seeds", "message"),
    [
        ([], "must not be empty"),
        ([0, 1.5], r"seeds\[1\] must be a whole number, got 1.5"),
        ([0, True], r"seeds\[1\] must be a whole number"),
        ([3, -1], r"seeds\[1\] must be a whole number >= 0, got -1"),
        ([2, 5, 2], r"duplicates \[2\]"),
        ("0-9", "list of whole numbers"),
        (7, "list of whole numbers"),
    ],
)
def test_bad_seeds_are_rejected(seeds: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_seeds(seeds)
    with pytest.raises(ValueError, match=message):
        evaluate(IntegratingWheelLoop, "paper", seeds)


def test_seeds_may_be_any_iterable_of_integers() -> None:
    assert check_seeds(range(3)) == (0, 1, 2)
    assert check_seeds(np.array([5, 2])) == (5, 2)


def test_bad_scenario_env_arguments_and_policies_are_rejected() -> None:
    with pytest.raises(ValueError, match="unknown scenario 'moon'"):
        evaluate(IntegratingWheelLoop, "moon", [0])
    with pytest.raises(ValueError, match="must not set"):
        evaluate(IntegratingWheelLoop, "paper", [0], {"num_envs": 3})
    with pytest.raises(ValueError, match="predict"):
        evaluate(42, "paper", [0])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="returned"):
        evaluate(lambda env: "not a policy", "paper", [0])  # type: ignore[arg-type, return-value]

    class WrongShape:
        def predict(
            self, observation: Any, state: Any = None, episode_start: Any = None, deterministic: bool = True
        ):
            return np.zeros(4), state

    with pytest.raises(ValueError, match=r"shape \(4,\), expected \(2, 4\)"):
        evaluate(WrongShape(), "paper", [0, 1], {"duration": 0.1})


def test_parse_seeds() -> None:
    assert parse_seeds(["0-3"]) == [0, 1, 2, 3]
    assert parse_seeds(["0-2,7", "10"]) == [0, 1, 2, 7, 10]
    for bad, message in (
        ("3-1", "reversed"),
        ("a", "ranges like"),
        ("-1", "ranges like"),
        ("0-2,1", "duplicates"),
    ):
        with pytest.raises(ValueError, match=message):
            parse_seeds([bad])


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as file:
        return list(csv.DictReader(file))


def test_mecanum_eval_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import baselines

    argv = ["--policy", "pid", "nnasmc", "--scenario", "paper", "randomized", "--seeds", "0-2"]
    assert evaluate_main([*argv, "--duration", "1", "--out", str(tmp_path)]) == 0
    table = capsys.readouterr().out.strip().splitlines()  # no note on the CPU: no saved model
    assert len(table) == 2 + 4 and table[2].startswith("| pid | paper | 3 | 0 |")
    rows = read_csv(tmp_path / "episodes.csv")
    assert [(r["policy"], r["scenario"], r["seed"]) for r in rows] == [
        (p, s, str(seed)) for p in ("pid", "nnasmc") for s in ("paper", "randomized") for seed in range(3)
    ]
    # A row recomputed independently: the controller stepped in a single env.
    env = MecanumTrackEnv(scenario="randomized", duration=1.0)
    recorder = record_episode(env, baselines.make("nnasmc", env), seed=2)
    expected = episode_metrics(recorder, torque_limit=env.torque_limit)
    row = next(r for r in rows if (r["policy"], r["scenario"], r["seed"]) == ("nnasmc", "randomized", "2"))
    for name, value in expected.items():
        if math.isnan(value):
            assert row[name] == ""
        else:
            assert float(row[name]) == pytest.approx(value, rel=1e-9, abs=1e-15), name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["settings"]["seeds"] == [0, 1, 2]
    stats = summary["results"]["pid"]["randomized"]["position_rmse"]
    values = [
        float(r["position_rmse"]) for r in rows if (r["policy"], r["scenario"]) == ("pid", "randomized")
    ]
    assert stats["mean"] == pytest.approx(np.mean(values), rel=1e-12) and stats["n"] == 3
    # No disturbance within 1 s of the paper scenario: undefined, written as null.
    assert summary["results"]["pid"]["paper"]["disturbance_rmse"]["mean"] is None


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "lqr"], "unknown policy 'lqr'"),
        (["--policy", "missing/model.zip"], "unknown policy 'missing/model.zip'"),
        (["--policy", "pid", "--scenario", "moon"], "unknown scenario 'moon'"),
        (["--policy", "pid", "--seeds", "9-2"], "reversed"),
        (["--policy", "pid", "pid"], "given once"),
        (["--policy", "pid", "--control-period", "-0.01"], "control_period must be > 0"),
    ],
)
def test_mecanum_eval_rejects_bad_input(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert evaluate_main([*argv, "--duration", "0.1", "--out", str(tmp_path)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "episodes.csv").exists()


def test_mecanum_eval_scores_a_saved_model(tmp_path: Path) -> None:
    """A saved residual model whose residual is zero scores exactly as its base controller."""
    from stable_baselines3 import PPO

    from agents import PolicySpec, ResidualSpec, make_env, save_policy, zero_last_layer

    env_kwargs = {"scenario": "paper", "duration": 1.0}
    residual = ResidualSpec(base="nnasmc")
    model = PPO("MlpPolicy", make_env(env_kwargs, residual), n_steps=64, batch_size=64, seed=0, device="cpu")
    zero_last_layer(model)
    path = save_policy(model, tmp_path / "zero_residual.zip", PolicySpec("ppo", env_kwargs, residual))
    argv = ["--policy", "nnasmc", str(path), "--scenario", "randomized", "--seeds", "0-2", "--duration", "1"]
    assert evaluate_main([*argv, "--out", str(tmp_path / "out")]) == 0
    rows = read_csv(tmp_path / "out" / "episodes.csv")
    base = [{k: v for k, v in r.items() if k != "policy"} for r in rows if r["policy"] == "nnasmc"]
    learned = [{k: v for k, v in r.items() if k != "policy"} for r in rows if r["policy"] == str(path)]
    assert len(base) == 3 and learned == base
