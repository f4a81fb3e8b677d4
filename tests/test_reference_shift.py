"""The reference-shift channel of a residual agent, against the base controller on shifted observations."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from numpy.typing import NDArray
from stable_baselines3.common.env_util import make_vec_env

import baselines
from agents import PolicySpec, ResidualSpec, ResidualWrapper, load_policy, make_env, make_model, save_policy
from agents.policy import action_shape, observation_shape
from agents.residual import SHIFTED_ENTRIES, ResidualComposition, RuledResidual, make_base_policy
from agents.residual_vec import residual_vec_env
from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.sensors import SensorNoise, Sensors

S2R = {"scenario": "randomized_s2r", "duration": 0.3}
TUNED = Path(__file__).parents[1] / "train" / "configs" / "tuned" / "smc_randomized_s2r.yaml"


@pytest.mark.parametrize(
    ("shifts", "size"), [({"reference_shift": 0.02}, 7), ({"reference_shift": 0.02, "time_shift": 0.02}, 8)]
)
def test_a_zero_residual_with_shift_channels_is_the_base_controller_bit_for_bit(
    shifts: dict[str, float], size: int
) -> None:
    spec = ResidualSpec(base="smc", scale=0.3, **shifts)
    assert spec.action_size == size and action_shape(spec) == (size,)
    wrapped = ResidualWrapper(MecanumTrackEnv(**S2R), spec)
    assert wrapped.action_space.shape == (size,)
    bare = MecanumTrackEnv(**S2R)
    base = baselines.make("smc", bare)
    for seed in (1, 2):
        wrapped.reset(seed=seed)
        obs, _ = bare.reset(seed=seed)
        base.reset()
        done = False
        while not done:
            _, _, terminated, truncated, info = wrapped.step(np.zeros(size, dtype=np.float32))
            obs, _, _, _, bare_info = bare.step(base.predict(obs)[0])
            np.testing.assert_array_equal(info["torque_command"], bare_info["torque_command"])
            done = terminated or truncated


def test_the_base_controller_sees_the_last_shift_from_the_next_step_and_none_at_a_start() -> None:
    """Three robots, random residuals, robot 1 flagged as starting an episode mid-way: the
    composition's actions equal those of a second base controller fed the pose errors plus the
    shift chosen one step earlier (zero at each start), with the torque residual added."""
    venv = MecanumTrackVectorEnv(num_envs=3, scenario="randomized_s2r")
    spec = ResidualSpec(base="smc", scale=0.25, reference_shift=0.02)
    composition = ResidualComposition(make_base_policy(spec, venv), spec)
    independent = baselines.make("smc", venv)
    rng = np.random.default_rng(5)
    obs, _ = venv.reset(seed=9)
    starts = np.ones(3, dtype=bool)
    shift = np.zeros((3, 3), dtype=np.float32)
    for t in range(40):
        if t == 20:
            starts[1] = True
        composition.observe(obs, starts)
        seen = obs.copy()
        seen[:, list(SHIFTED_ENTRIES)] += np.where(starts[:, None], 0.0, shift).astype(np.float32)
        expected_base = independent.predict(seen, episode_start=starts)[0]
        residual = rng.uniform(-1.5, 1.5, size=(3, 7))
        applied = composition.compose(residual)
        np.testing.assert_array_equal(
            applied, np.clip(np.asarray(expected_base, np.float64) + 0.25 * residual[:, :4], -1, 1)
        )
        shift = (np.float32(0.02) * np.clip(residual[:, 4:].astype(np.float32), -1, 1)).astype(np.float32)
        obs, _, _, _, _ = venv.step(applied)
        starts = np.zeros(3, dtype=bool)


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf"), "0.02", None])
def test_a_bad_reference_shift_is_refused_naming_it(bad: Any) -> None:
    with pytest.raises(ValueError, match=r"residual\.reference_shift"):
        ResidualSpec(base="smc", reference_shift=bad)


def test_the_vector_env_refuses_torque_only_actions_when_it_has_a_shift_channel() -> None:
    venv = residual_vec_env(2, S2R, ResidualSpec(base="smc", reference_shift=0.02))
    venv.reset()
    with pytest.raises(ValueError, match=r"shape \(2, 7\)"):
        venv.step(np.zeros((2, 4), dtype=np.float32))


def test_saved_policy_records_the_shift_and_load_policy_rebuilds_it(tmp_path: Path) -> None:
    residual = ResidualSpec(base="smc", scale=0.3, history=1, reference_shift=0.02)
    assert observation_shape(residual) == (15 + 11,) and action_shape(residual) == (7,)
    venv = make_vec_env(lambda: make_env(S2R, residual), n_envs=1, seed=0)
    model = make_model("ppo", venv, {"policy_kwargs": {"net_arch": [16], "log_std_init": 0.0}}, seed=0)
    path = save_policy(model, tmp_path / "agent", PolicySpec("ppo", dict(S2R), residual, (26,), (7,)))
    policy = load_policy(path)
    wrapped = make_env(S2R, residual)
    bare = MecanumTrackEnv(**S2R)
    obs, _ = wrapped.reset(seed=3)
    bare_obs, _ = bare.reset(seed=3)
    start, done, shifted = True, False, 0
    while not done:
        residual_action = model.predict(obs, deterministic=True)[0]
        shifted += bool(np.abs(residual_action[4:]).max() > 0)
        action, _ = policy.predict(bare_obs, episode_start=np.array([start]))
        start = False
        obs, _, terminated, truncated, info = wrapped.step(residual_action)
        bare_obs, _, _, _, bare_info = bare.step(action)
        np.testing.assert_array_equal(info["torque_command"], bare_info["torque_command"])
        done = terminated or truncated
    assert shifted > 0, "the untrained model must use the shift channel for the test to mean anything"
    # A description saved before the shift existed has none, and torque actions only.
    description = json.loads(path.with_suffix(".json").read_text())
    assert description["residual"]["reference_shift"] == 0.02 and description["action_shape"] == [7]
    del description["residual"]["reference_shift"]
    description["action_shape"] = [4]
    assert PolicySpec.from_dict(description).residual.reference_shift == 0.0


def latency_shift(env: Any, latency: float) -> RuledResidual:
    """The tuned SMC with its reference moved back by the distance travelled in ``latency``."""
    spec = ResidualSpec(
        base="smc", base_options=yaml.safe_load(TUNED.read_text()), scale=0.3, reference_shift=0.05
    )

    def rule(obs: NDArray[np.float32]) -> NDArray[np.float64]:
        residual = np.zeros((obs.shape[0], 7))
        residual[:, 4:6] = -latency * obs[:, 5:7] / 0.05  # minus the reference velocity x latency
        return residual

    return RuledResidual(env, spec, rule)


@pytest.mark.slow
def test_a_shift_by_the_distance_travelled_in_the_latency_removes_the_latency_error() -> None:
    """Under a 20 ms sensor latency alone, an integrating controller settles where its old
    measurement meets the current reference: ahead of the reference by ``v * latency``. Shifting
    its reference back by that much brings the true settled error back near the latency-free one."""
    quiet = replace(
        make_scenario("randomized"),
        disturbances=(),
        sensor_noise=SensorNoise(position=0.0, heading=0.0, wheel_speed=0.0),
    )
    late = replace(quiet, sensors=Sensors(latency=0.02))
    seeds = range(3)

    def settled(scenario: Any, latency: float) -> float:
        result = evaluate(lambda env: latency_shift(env, latency), scenario, seeds)
        return float(np.mean([episode["settled_rmse"] for episode in result.episodes]))

    without, with_latency, shifted = settled(quiet, 0.0), settled(late, 0.0), settled(late, 0.02)
    assert with_latency > 2.0 * without
    assert shifted < 0.3 * with_latency


# The time-shift channel: the reference moved along its own course.

MPC_TUNED = Path(__file__).parents[1] / "train" / "configs" / "tuned" / "mpc_randomized_s2r.yaml"


def test_the_base_controller_sees_the_reference_moved_along_its_course_by_the_time_shift() -> None:
    """Both channels at once, random residuals, a mid-way start: the base controller's actions
    equal those of a second one fed the reference a time ``tau`` later to second order (pose
    errors plus ``v tau + a tau^2 / 2`` and the spatial shift, velocity plus ``a tau``), computed
    here in float64 from the observation's entries, with ``tau`` chosen one step earlier."""
    venv = MecanumTrackVectorEnv(num_envs=3, scenario="randomized")
    spec = ResidualSpec(base="pid", scale=0.25, reference_shift=0.01, time_shift=0.05)
    composition = ResidualComposition(make_base_policy(spec, venv), spec)
    independent = baselines.make("pid", venv)
    rng = np.random.default_rng(8)
    obs, _ = venv.reset(seed=2)
    starts = np.ones(3, dtype=bool)
    shift, tau = np.zeros((3, 3)), np.zeros(3)
    for t in range(40):
        if t == 25:
            starts[2] = True
        composition.observe(obs, starts)
        seen = obs.astype(np.float64)
        moving = np.where(starts, 0.0, tau)[:, None]
        velocity, acceleration = seen[:, 5:8].copy(), seen[:, 8:11]
        along = moving * velocity + 0.5 * moving**2 * acceleration
        seen[:, 0:3] += np.where(starts[:, None], 0.0, shift) + along
        seen[:, 5:8] += moving * acceleration
        expected = independent.predict(seen.astype(np.float32), episode_start=starts)[0]
        residual = rng.uniform(-1.5, 1.5, size=(3, 8))
        applied = composition.compose(residual)
        np.testing.assert_allclose(
            applied, np.clip(np.asarray(expected, np.float64) + 0.25 * residual[:, :4], -1, 1), atol=1e-5
        )
        shift = 0.01 * np.clip(residual[:, 4:7], -1, 1)
        tau = 0.05 * np.clip(residual[:, 7], -1, 1)
        obs, _, _, _, _ = venv.step(applied)
        starts = np.zeros(3, dtype=bool)
    assert np.abs(tau).max() > 0.01, "the residuals must use the channel for the test to mean anything"


@pytest.mark.parametrize("bad", [-0.01, float("nan"), float("inf"), "0.02", None])
def test_a_bad_time_shift_is_refused_naming_it(bad: Any) -> None:
    with pytest.raises(ValueError, match=r"residual\.time_shift"):
        ResidualSpec(base="smc", time_shift=bad)


def test_a_description_saved_before_the_time_shift_has_none() -> None:
    spec = ResidualSpec(base="smc", reference_shift=0.02)
    values = PolicySpec("ppo", dict(S2R), spec, (15,), (7,)).to_dict()
    del values["residual"]["time_shift"]
    restored = PolicySpec.from_dict(values).residual
    assert restored is not None and restored.time_shift == 0.0 and restored.action_size == 7


def time_shift(env: Any, tau: float) -> RuledResidual:
    """The tuned MPC of ``randomized_s2r`` (latency belief 10 ms) with a constant time shift ``tau``."""
    options = yaml.safe_load(MPC_TUNED.read_text())
    spec = ResidualSpec(base="mpc", base_options=options, scale=0.1, time_shift=0.02)

    def rule(obs: NDArray[np.float32]) -> NDArray[np.float64]:
        residual = np.zeros((obs.shape[0], 5))
        residual[:, 4] = tau / 0.02
        return residual

    return RuledResidual(env, spec, rule)


@pytest.mark.slow
def test_a_time_shift_by_the_latency_belief_error_is_worth_the_right_belief() -> None:
    """Under a 20 ms latency the tuned MPC, which believes 10 ms, settles ``10 ms * v`` off its
    reference. A time shift of ``L' - L = -10 ms`` brings it to what its Smith predictor gives
    with the right belief (``model_latency: 0.02``), an independent computation of the same
    correction; without the shift it is much worse."""
    effects = {
        "actuator": {"delay": 0.0, "time_constant": 0.03, "coulomb_friction": 1.0},
        "sensors": {"latency": 0.02, "encoder_counts": 2048.0},
        "duration": 15.0,
    }
    seeds = range(3)
    options = yaml.safe_load(MPC_TUNED.read_text())

    def settled(policy: Any) -> float:
        return float(evaluate(policy, "randomized_s2r", seeds, effects).summary["settled_rmse"]["mean"])

    unshifted = settled(lambda env: time_shift(env, 0.0))
    shifted = settled(lambda env: time_shift(env, -0.01))
    believed = settled(lambda env: baselines.make("mpc", env, **{**options, "model_latency": 0.02}))
    assert shifted < 0.75 * unshifted
    assert shifted < 1.15 * believed
