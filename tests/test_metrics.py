"""Metrics against independent computations on synthetic and simulated records."""

from __future__ import annotations

import math
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import mecanum_gym  # noqa: F401  (registers the env)
from mecanum_gym.envs.info import INFO_FIELDS
from mecanum_gym.evaluation.metrics import (
    METRICS,
    EpisodeRecorder,
    aggregate_metrics,
    batch_metrics,
    episode_metrics,
    inferred_disturbance_window,
)


def synthetic(
    steps: int = 200,
    dt: float = 0.01,
    error_xy: tuple[float, float] = (0.0, 0.0),
    error_phi: float = 0.0,
) -> dict[str, Any]:
    """Records of ``steps`` steps on a moving reference, with a fixed pose error (reference - pose)."""
    time = np.arange(steps + 1) * dt
    reference = np.stack([np.cos(time), np.sin(time), 0.3 * time], axis=1)
    pose = reference - np.array([error_xy[0], error_xy[1], error_phi])
    records = {
        key: np.zeros((steps + 1, *field.shape), dtype=field.dtype) for key, field in INFO_FIELDS.items()
    }
    return {**records, "time": time, "pose": pose, "reference": reference}


def as_infos(arrays: dict[str, Any], terminated: bool = False) -> list[dict[str, Any]]:
    infos = [
        {key: (value[k] if value.ndim > 1 else value[k].item()) for key, value in arrays.items()}
        for k in range(len(arrays["time"]))
    ]
    if terminated:
        infos[-1]["termination_reason"] = "error_bound"
    return infos


def test_constant_error() -> None:
    records = synthetic(steps=300, dt=0.02, error_xy=(0.3, -0.4), error_phi=0.2)
    m = episode_metrics(records)
    assert m["position_rmse"] == pytest.approx(0.5, rel=1e-12)
    assert m["max_position_error"] == pytest.approx(0.5, rel=1e-12)
    assert m["settled_rmse"] == pytest.approx(0.5, rel=1e-12)
    assert m["heading_rmse"] == pytest.approx(0.2, rel=1e-9)
    assert m["iae"] == pytest.approx(0.5 * 300 * 0.02, rel=1e-12)
    assert m["duration"] == pytest.approx(6.0)
    assert m["terminated"] == 0.0
    assert math.isnan(m["disturbance_rmse"]) and math.isnan(m["disturbance_max"])
    assert m["control_energy"] == 0.0 and m["peak_torque"] == 0.0 and m["chattering"] == 0.0
    assert set(m) == set(METRICS)


def test_heading_error_is_wrapped() -> None:
    records = synthetic(steps=10)
    records["reference"][:, 2] = math.pi - 0.1
    records["pose"][:, 2] = -math.pi + 0.1
    assert episode_metrics(records)["heading_rmse"] == pytest.approx(0.2, rel=1e-9)


def test_sinusoidal_error() -> None:
    # e_x(t) = A sin(w t) over three whole periods, sampled at N + 1 records.
    amplitude, omega, periods, steps = 0.2, 2.0, 3, 3000
    duration = periods * 2 * math.pi / omega
    dt = duration / steps
    records = synthetic(steps=steps, dt=dt)
    error = amplitude * np.sin(omega * records["time"])
    records["pose"][:, 0] = records["reference"][:, 0] - error
    m = episode_metrics(records, settle_time=0.0)
    # Samples k = 0..N-1 of sin^2 over whole periods average exactly 1/2; the last one is 0.
    assert m["position_rmse"] == pytest.approx(amplitude * math.sqrt(steps / 2 / (steps + 1)), rel=1e-9)
    assert m["settled_rmse"] == pytest.approx(m["position_rmse"], rel=1e-12)
    # |A sin| integrates to 4 A / w per period; the trapezoidal error is O(dt^2) except at the kinks.
    assert m["iae"] == pytest.approx(periods * 4 * amplitude / omega, rel=1e-5)
    assert m["max_position_error"] == pytest.approx(amplitude, rel=1e-5)


def test_iae_of_a_ramp_is_exact() -> None:
    # The trapezoidal rule integrates a linear error exactly, on uneven steps too.
    records = synthetic(steps=20)
    records["time"] = np.cumsum(np.r_[0.0, np.linspace(0.01, 0.05, 20)])
    records["pose"][:, 0] = records["reference"][:, 0] - 0.5 * records["time"]
    end = records["time"][-1]
    assert episode_metrics(records)["iae"] == pytest.approx(0.25 * end**2, rel=1e-12)


def test_torque_step_energy_peak_and_chattering() -> None:
    steps, dt = 100, 0.01
    records = synthetic(steps=steps, dt=dt)
    first = np.array([1.0, -2.0, 3.0, 0.5])
    second = np.array([-1.0, 2.0, 1.0, 0.5])
    records["torque"][1:51] = first
    records["torque"][51:] = second
    records["torque"][0] = 100.0  # the reset record describes no step: ignored
    m = episode_metrics(records)
    assert m["control_energy"] == pytest.approx(
        50 * dt * first @ first + 50 * dt * second @ second, rel=1e-12
    )
    assert m["peak_torque"] == 3.0
    # One jump among the 99 differences between consecutive steps.
    assert m["chattering"] == pytest.approx(np.mean(np.abs(second - first)) / 99, rel=1e-12)


def test_chattering_of_an_alternating_torque() -> None:
    records = synthetic(steps=40)
    records["torque"][1:] = 5.0 * (-1.0) ** np.arange(40)[:, None]
    assert episode_metrics(records)["chattering"] == pytest.approx(10.0)


def test_saturated_fraction_leaves_out_the_reset_record() -> None:
    records = synthetic(steps=8)
    records["saturated"][:] = [True, True, False, True, False, False, False, True, False]
    assert episode_metrics(records)["saturation_fraction"] == pytest.approx(3 / 8)


def test_torque_at_the_limit_counts_as_saturated_when_the_limit_is_given() -> None:
    records = synthetic(steps=4)
    records["torque"][1:] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, -30.0, 0.0, 0.0],
        [0.0, 0.0, 29.9, 0.0],
        [30.0, 0, 0, 0],
    ]
    records["saturated"][1] = True
    assert episode_metrics(records)["saturation_fraction"] == 0.25
    assert episode_metrics(records, torque_limit=30.0)["saturation_fraction"] == 0.75
    with pytest.raises(ValueError, match="torque_limit"):
        episode_metrics(records, torque_limit=0.0)


def test_disturbance_window_inferred_and_given() -> None:
    steps, dt = 100, 0.1
    records = synthetic(steps=steps, dt=dt)
    error = np.full(steps + 1, 0.1)
    error[30:61] = 1.0 + np.arange(31) / 100.0  # records 30..60, t = 3.0..6.0
    records["pose"][:, 1] = records["reference"][:, 1] - error
    records["windowed_disturbance"][30:61] = np.array([0.0, 2.0, 0.0, -1.0])
    records["windowed_disturbance"][0] = 5.0  # the reset record describes no step: ignored
    records["disturbance"][:] = 0.3  # white noise all along: not part of the window
    window = inferred_disturbance_window(records["time"], records["windowed_disturbance"])
    assert window == pytest.approx((3.0, 6.0))
    m = episode_metrics(records)
    assert m["disturbance_rmse"] == pytest.approx(math.sqrt(np.mean(error[30:61] ** 2)), rel=1e-12)
    assert m["disturbance_max"] == pytest.approx(1.3, rel=1e-12)
    given = episode_metrics(records, disturbance_window=(4.0, 5.0))
    assert given["disturbance_rmse"] == pytest.approx(math.sqrt(np.mean(error[40:51] ** 2)), rel=1e-12)
    assert given["disturbance_max"] == pytest.approx(error[50], rel=1e-12)
    after_end = episode_metrics(records, disturbance_window=(20.0, 30.0))
    assert math.isnan(after_end["disturbance_rmse"])


def test_settle_time_leaves_out_the_transient() -> None:
    steps, dt = 1000, 0.01
    records = synthetic(steps=steps, dt=dt)
    error = np.where(records["time"] < 5.0 - 1e-9, 1.0, 0.1)
    records["pose"][:, 0] = records["reference"][:, 0] - error
    m = episode_metrics(records)
    assert m["settled_rmse"] == pytest.approx(0.1, rel=1e-12)
    assert m["position_rmse"] == pytest.approx(math.sqrt((500 * 1.0 + 501 * 0.01) / 1001), rel=1e-12)
    assert episode_metrics(records, settle_time=2.0)["settled_rmse"] == pytest.approx(
        math.sqrt((300 + 501 * 0.01) / 801), rel=1e-12
    )
    assert math.isnan(episode_metrics(records, settle_time=20.0)["settled_rmse"])


def test_input_forms_agree_and_termination_is_read() -> None:
    records = synthetic(steps=50, error_xy=(0.1, 0.2))
    records["torque"][1:] = np.linspace(0, 3, 50)[:, None] * np.array([1.0, -1.0, 2.0, 0.0])
    from_arrays = episode_metrics({**records, "terminated": True})
    from_infos = episode_metrics(as_infos(records, terminated=True))
    recorder = EpisodeRecorder()
    for info in as_infos(records, terminated=True):
        recorder.add(info)
    assert recorder.ended and len(recorder) == 51
    np.testing.assert_equal(from_infos, from_arrays)
    np.testing.assert_equal(episode_metrics(recorder), from_arrays)
    assert from_infos["terminated"] == 1.0
    assert episode_metrics(as_infos(records))["terminated"] == 0.0


def test_recorder_refuses_records_after_the_end() -> None:
    records = as_infos(synthetic(steps=3))
    recorder = EpisodeRecorder()
    recorder.add(records[0])
    recorder.add(records[1], truncated=True)
    with pytest.raises(ValueError, match="has ended"):
        recorder.add(records[2])
    with pytest.raises(ValueError, match="lacks"):
        EpisodeRecorder().add({"time": 0.0})


def test_batch_metrics_equal_per_episode_metrics() -> None:
    long = synthetic(steps=60, error_xy=(0.2, 0.0))
    short = synthetic(steps=25, error_xy=(0.0, 0.7), error_phi=0.1)
    short["torque"][1:] = 2.0
    long["windowed_disturbance"][10:20] = 1.0
    padded = {key: np.zeros((2, *value.shape), dtype=value.dtype) for key, value in long.items()}
    for key in padded:
        padded[key][0] = long[key]
        padded[key][1, :26] = short[key]
        padded[key][1, 26:] = short[key][-1]
    padded["time"][1, 26:] = 0.0  # padding is ignored, even non-increasing times
    batch = batch_metrics(padded, lengths=[61, 26], terminated=np.array([False, True]))
    for row, (records, ended) in enumerate([(long, False), (short, True)]):
        single = episode_metrics({**records, "terminated": ended})
        for name, value in single.items():
            np.testing.assert_equal(batch[name][row], value, err_msg=name)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: r.pop("torque"), "lack 'torque'"),
        (lambda r: r.update(pose=r["pose"][:, :2]), r"records\['pose'\] must have shape \(L, 3\)"),
        (lambda r: r["reference"].__setitem__((3, 0), np.nan), "NaN"),
        (lambda r: r["time"].__setitem__(5, r["time"][4]), "increase strictly"),
        (lambda r: r.update(time=r["time"][:-1]), "disagree"),
        (lambda r: r.update(terminated="no"), "must be a bool"),
    ],
)
def test_malformed_records_are_rejected(change: Any, message: str) -> None:
    records = synthetic(steps=10)
    change(records)
    with pytest.raises(ValueError, match=message):
        episode_metrics(records)


def test_bad_options_and_too_short_episodes_are_rejected() -> None:
    records = synthetic(steps=10)
    with pytest.raises(ValueError, match="settle_time"):
        episode_metrics(records, settle_time=-1.0)
    with pytest.raises(ValueError, match="settle_time"):
        episode_metrics(records, settle_time=math.nan)
    with pytest.raises(ValueError, match="disturbance_window"):
        episode_metrics(records, disturbance_window=(5.0, 1.0))
    with pytest.raises(ValueError, match="length"):
        episode_metrics({key: value[:1] for key, value in records.items()})
    with pytest.raises(ValueError, match="list of info dicts"):
        episode_metrics(42)  # type: ignore[arg-type]


def test_metrics_of_a_simulated_episode_follow_the_held_torque() -> None:
    """A constant action on the env: energy is ||u||^2 T, saturation is read from the env."""
    env = gym.make("MecanumTrack-v0", scenario="nominal", duration=0.5, torque_limit=20.0)
    for action, clipped in ((np.array([0.5, -0.25, 0.1, 0.0]), False), (np.array([2.0, 0, 0, 0]), True)):
        _, info = env.reset(seed=3)
        recorder = EpisodeRecorder()
        recorder.add(info)
        while not recorder.ended:
            _, _, _, truncated, info = env.step(action.astype(np.float32))
            recorder.add(info, truncated=truncated)
        torque = 20.0 * np.clip(action.astype(np.float32), -1, 1)
        m = episode_metrics(recorder)
        assert len(recorder) == 51
        assert m["control_energy"] == pytest.approx(0.5 * torque @ torque, rel=1e-6)
        assert m["peak_torque"] == pytest.approx(np.max(np.abs(torque)), rel=1e-6)
        assert m["chattering"] == 0.0
        assert m["saturation_fraction"] == (1.0 if clipped else 0.0)
        at_limit = episode_metrics(recorder, torque_limit=20.0)["saturation_fraction"]
        assert at_limit == (1.0 if clipped else 0.0)
        assert m["duration"] == pytest.approx(0.5)


def test_aggregate_against_numpy_and_scipy() -> None:
    rng = np.random.default_rng(5)
    values = rng.normal(1.0, 0.3, 30)
    episodes = [{"position_rmse": v, "duration": 30.0 - v, "disturbance_rmse": math.nan} for v in values]
    summary = aggregate_metrics(episodes)
    rmse = summary["position_rmse"]
    assert rmse["n"] == 30
    assert rmse["mean"] == pytest.approx(values.mean(), rel=1e-12)
    assert rmse["std"] == pytest.approx(values.std(ddof=1), rel=1e-12)
    assert rmse["ci95"] == pytest.approx(
        stats.t.ppf(0.975, 29) * values.std(ddof=1) / math.sqrt(30), rel=1e-10
    )
    # The worst 10 % of 30 episodes: the 3 largest errors, the 3 shortest durations.
    assert rmse["cvar"] == pytest.approx(np.sort(values)[-3:].mean(), rel=1e-12)
    assert summary["duration"]["cvar"] == pytest.approx(np.sort(30.0 - values)[:3].mean(), rel=1e-12)
    absent = summary["disturbance_rmse"]
    assert absent["n"] == 0 and all(math.isnan(absent[key]) for key in ("mean", "std", "ci95", "cvar"))


def test_aggregate_of_identical_episodes_is_exact() -> None:
    value = 0.2563836216590499  # np.mean of ten copies of it is not exactly it
    stats = aggregate_metrics([{"iae": value}] * 10)["iae"]
    assert stats["mean"] == stats["cvar"] == value
    assert stats["std"] == 0.0 and stats["ci95"] == 0.0


def test_aggregate_of_few_episodes() -> None:
    one = aggregate_metrics([{"iae": 2.0}])["iae"]
    assert one["mean"] == one["cvar"] == 2.0 and one["n"] == 1
    assert math.isnan(one["std"]) and math.isnan(one["ci95"])
    two = aggregate_metrics([{"iae": 1.0}, {"iae": 3.0}, {"iae": math.nan}])["iae"]
    assert two["n"] == 2 and two["cvar"] == 3.0
    assert two["ci95"] == pytest.approx(stats.t.ppf(0.975, 1) * math.sqrt(2) / math.sqrt(2), rel=1e-10)
    with pytest.raises(ValueError, match="at least one"):
        aggregate_metrics([])
    with pytest.raises(ValueError, match="episode 1 has metrics"):
        aggregate_metrics([{"iae": 1.0}, {"iae": 1.0, "chattering": 0.0}])
    with pytest.raises(ValueError, match="cvar_fraction"):
        aggregate_metrics([{"iae": 1.0}], cvar_fraction=0.0)


@pytest.mark.parametrize("n", [2, 3])
def test_the_confidence_interval_uses_the_t_quantile_of_n_minus_1_degrees(n: int) -> None:
    # Closed forms of the 0.975 quantile: Cauchy (1 degree), tan(pi (p - 1/2)); 2 degrees,
    # (2p - 1) / sqrt(2 p (1 - p)).
    p = 0.975
    quantile = math.tan(math.pi * (p - 0.5)) if n == 2 else (2 * p - 1) / math.sqrt(2 * p * (1 - p))
    values = [1.0, 3.0, 8.0][:n]
    ci95 = aggregate_metrics([{"iae": v} for v in values])["iae"]["ci95"]
    assert ci95 == pytest.approx(quantile * np.std(values, ddof=1) / math.sqrt(n), rel=1e-12)


def test_without_scipy_the_interval_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "scipy.stats", None)
    assert aggregate_metrics([{"iae": 1.0}])["iae"]["mean"] == 1.0  # one value: no interval needed
    with pytest.raises(ImportError, match=r"mecanum-track\[stats\]"):
        aggregate_metrics([{"iae": 1.0}, {"iae": 2.0}])
