"""The batched simulator shared by the single env and the vector env.

:class:`BatchSimulator` owns the arrays of N robots and calls the compiled kernel on them. It knows
nothing of Gymnasium: the env is a batch of one, the vector env a batch of N, and both delegate
every physical computation here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym import kernel
from mecanum_gym.body_dynamics import BODY_COLS, DYNAMICS, encode_body
from mecanum_gym.observation import OBS_SIZE
from mecanum_gym.robot import RobotParams, forward_kinematics_matrix, inertia_matrix
from mecanum_gym.scenarios import EpisodeDraw, Scenario

__all__ = [
    "EXPLICIT_STABILITY_LIMITS",
    "RK4_STABILITY_LIMIT",
    "TERMINATION_REASONS",
    "BatchSimulator",
    "SimulationConfig",
]

#: Where the real negative axis leaves the stability region of classical RK4: ``|h lambda| < 2.785``.
RK4_STABILITY_LIMIT = 2.785

#: The same bound for the part each body model integrates explicitly: RK4 for the rigid models,
#: Heun's method (ROS2 without its contact Jacobian) for the wheels' viscous friction in the slip
#: model, whose stiff contact is implicit.
EXPLICIT_STABILITY_LIMITS = {"paper": RK4_STABILITY_LIMIT, "newton_euler": RK4_STABILITY_LIMIT, "traction": 2.0}

#: ``info["termination_reason"]`` for each terminating kernel status.
TERMINATION_REASONS = {
    kernel.STATUS_ERROR_BOUND: "error_bound",
    kernel.STATUS_NON_FINITE: "non_finite_state",
}


@dataclass(frozen=True)
class SimulationConfig:
    """How the scenario is simulated and scored.

    :param control_period: time between two actions, s (the torque is held in between). The
        default, 10 ms, is the period of a typical embedded wheel-speed loop and gives RL agents
        episodes of 3000 decisions for the paper's 30 s; use 0.001 for a 1 kHz loop closest to the
        paper's continuous-time runs.
    :param physics_substeps: integrator steps per control period. The default, 1, keeps a whole
        ``paper`` episode within 1e-6 m of a solution with 1e-5 s physics steps (see
        ``tests/test_integrator.py``); the fastest wheel mode of the paper robot decays at
        14 1/s, far inside RK4's stability region at 10 ms. The slip model's accuracy against
        the step is measured by ``python -m benchmarks.traction_integrator``.
    :param error_bound: the episode terminates when the position error exceeds it, m.
    :param reward_position_scale: ``sigma_p`` of the reward, m.
    :param reward_heading_scale: ``sigma_phi`` of the reward, rad.
    :param reward_effort_weight: ``c_u``, weight of the mean squared normalised torque.
    :param reward_rate_weight: ``c_du``, weight of the mean squared change of normalised torque.
    :param slip_tolerance: the slip model's local error tolerance: each ROS2 step keeps its error
        estimate below ``slip_tolerance * (1 + |y_i|)`` in RMS over the state, in SI units (see
        :mod:`mecanum_gym.body_dynamics`). Unused by the rigid models.
    """

    control_period: float = 0.01
    physics_substeps: int = 1
    error_bound: float = 3.0
    reward_position_scale: float = 0.1
    reward_heading_scale: float = 0.1
    reward_effort_weight: float = 0.05
    reward_rate_weight: float = 0.0
    slip_tolerance: float = 1e-5

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
                raise ValueError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{f.name} must be finite, got {value!r}")
        if isinstance(self.physics_substeps, float) and not self.physics_substeps.is_integer():
            raise ValueError(f"physics_substeps must be a whole number, got {self.physics_substeps!r}")
        object.__setattr__(self, "physics_substeps", int(self.physics_substeps))
        if self.physics_substeps < 1:
            raise ValueError(f"physics_substeps must be >= 1, got {self.physics_substeps}")
        for name in (
            "control_period", "error_bound", "reward_position_scale", "reward_heading_scale", "slip_tolerance",
        ):  # fmt: skip
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("reward_effort_weight", "reward_rate_weight"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")

    @property
    def physics_step(self) -> float:
        """The RK4 step, s."""
        return self.control_period / self.physics_substeps


def friction_rate(robot: RobotParams) -> float:
    """The fastest decay rate of the wheel dynamics, ``max eig(M^-1 D) = D / min eig(M)``, 1/s."""
    return robot.friction / float(np.linalg.eigvalsh(inertia_matrix(robot))[0])


class BatchSimulator:
    """N robots of one scenario, stepped together by the compiled kernel.

    :param scenario: what is simulated (each row gets its own draw of it).
    :param config: how it is simulated and scored.
    :param num_rows: the batch size N.
    :raises ValueError: a configuration that RK4 cannot integrate stably for some robot of the
        scenario's uncertainty box, or an episode shorter than one control period.
    """

    def __init__(self, scenario: Scenario, config: SimulationConfig, num_rows: int) -> None:
        if int(num_rows) != num_rows or num_rows < 1:
            raise ValueError(f"the number of robots must be a whole number >= 1, got {num_rows!r}")
        n = int(num_rows)
        self.scenario = scenario
        self.config = config
        self.num_rows = n
        self.max_steps = round(scenario.duration / config.control_period)
        if self.max_steps < 1:
            raise ValueError(
                f"duration {scenario.duration} s is shorter than one control period {config.control_period} s"
            )
        for robot in scenario.uncertainty.corners(scenario.robot):
            self._check_stable(robot)
        self.cfg = np.zeros(kernel.CFG_SIZE)
        self.cfg[kernel.CFG_DT] = config.control_period
        self.cfg[kernel.CFG_SUBSTEPS] = config.physics_substeps
        self.cfg[kernel.CFG_TORQUE_LIMIT] = scenario.torque_limit
        self.cfg[kernel.CFG_ERROR_BOUND] = config.error_bound
        self.cfg[kernel.CFG_POSITION_SCALE] = config.reward_position_scale
        self.cfg[kernel.CFG_HEADING_SCALE] = config.reward_heading_scale
        self.cfg[kernel.CFG_EFFORT_WEIGHT] = config.reward_effort_weight
        self.cfg[kernel.CFG_RATE_WEIGHT] = config.reward_rate_weight
        self.cfg[kernel.CFG_NOISE_POSITION] = scenario.sensor_noise.position
        self.cfg[kernel.CFG_NOISE_HEADING] = scenario.sensor_noise.heading
        self.cfg[kernel.CFG_NOISE_WHEEL] = scenario.sensor_noise.wheel_speed
        self.cfg[kernel.CFG_DYNAMICS] = DYNAMICS[scenario.body_model]
        self.cfg[kernel.CFG_SLIP_TOLERANCE] = config.slip_tolerance
        k = max(1, len(scenario.disturbances))
        self.state = np.zeros((n, kernel.STATE_SIZE))
        self.steps = np.zeros(n, dtype=np.int64)
        self.minv = np.zeros((n, 4, 4))
        self.fkin = np.zeros((n, 3, 4))
        self.friction = np.zeros(n)
        self.body = np.zeros((n, BODY_COLS))
        self.traj = np.zeros((n, kernel.TRAJ_COLS))
        self.dist = np.zeros((n, k, kernel.DIST_COLS))
        self.keys = np.zeros(n, dtype=np.uint64)
        self.obs = np.zeros((n, OBS_SIZE), dtype=np.float32)
        self.reward = np.zeros(n)
        self.status = np.zeros(n, dtype=np.int64)
        self.ref_pose = np.zeros((n, 3))
        self.torque = np.zeros((n, 4))
        self.mean_dist = np.zeros((n, 4))
        self.traction = np.zeros((n, 4))
        self.slip = np.zeros((n, 4))
        self.saturated = np.zeros(n, dtype=bool)
        self.robots: list[RobotParams | None] = [None] * n
        self.all_rows = np.ones(n, dtype=bool)
        self._arrays = (
            self.state, self.steps, self.minv, self.fkin, self.friction, self.body, self.traj,
            self.dist, self.keys, self.cfg, self.obs, self.reward, self.status, self.ref_pose,
            self.torque, self.mean_dist, self.traction, self.slip, self.saturated,
        )  # fmt: skip

    def _check_stable(self, robot: RobotParams) -> None:
        rate = friction_rate(robot)
        h = self.config.physics_step
        limit = EXPLICIT_STABILITY_LIMITS[self.scenario.body_model]
        if h * rate >= limit:
            raise ValueError(
                f"physics step {h:.4g} s (control_period / physics_substeps) cannot be integrated "
                f"stably: the fastest wheel mode decays at {rate:.4g} 1/s and the integrator needs "
                f"step * rate < {limit}; use a physics step below {limit / rate:.4g} s"
            )

    def load(self, rows: Sequence[int], draws: Sequence[EpisodeDraw]) -> None:
        """Start new episodes on ``rows`` from ``draws`` (robot at rest at the drawn pose)."""
        for i, draw in zip(rows, draws, strict=True):
            if draw.disturbances.shape != self.dist.shape[1:]:
                raise ValueError("episode draw does not match the scenario's disturbance table")
            self._check_stable(draw.robot)
            self.robots[i] = draw.robot
            self.state[i] = 0.0
            self.state[i, kernel.STATE_POSE : kernel.STATE_POSE + 3] = draw.initial_pose
            self.steps[i] = 0
            self.minv[i] = np.linalg.inv(inertia_matrix(draw.robot))
            self.fkin[i] = forward_kinematics_matrix(draw.robot)
            self.friction[i] = draw.robot.friction
            self.body[i] = encode_body(draw.robot, *(draw.traction or ()))
            self.traj[i] = draw.trajectory
            self.dist[i] = draw.disturbances
            self.keys[i] = np.uint64(draw.noise_key)
            self.reward[i] = 0.0
            self.status[i] = kernel.STATUS_OK
            self.torque[i] = 0.0
            self.mean_dist[i] = 0.0
            self.traction[i] = 0.0
            self.slip[i] = 0.0
            self.saturated[i] = False
        kernel.observe_batch(
            np.asarray(rows, dtype=np.int64), self.state, self.steps, self.traj, self.keys,
            self.cfg, self.obs, self.ref_pose,
        )  # fmt: skip

    def step(self, action: NDArray[np.floating], active: NDArray[np.bool_] | None = None) -> None:
        """Advance the ``active`` rows (default all) by one control period.

        :param action: ``(N, 4)`` normalised torques.
        :raises ValueError: wrong shape, or a NaN or infinite entry in an active row (then no
            row is changed).
        """
        if action.shape != (self.num_rows, 4):
            raise ValueError(
                f"action must have shape {(self.num_rows, 4) if self.num_rows > 1 else (4,)} "
                f"(four normalised wheel torques), got {action.shape}"
            )
        rows = self.all_rows if active is None else active
        bad = kernel.first_bad_action(rows, action)
        if bad >= 0:
            where = f" in row {bad}" if self.num_rows > 1 else ""
            raise ValueError(f"action must be finite, got {action[bad].tolist()}{where}")
        if self.num_rows >= kernel.PARALLEL_MIN_ROWS:
            kernel.step_batch_parallel(rows, action, *self._arrays)
        else:
            kernel.step_rows(0, self.num_rows, rows, action, *self._arrays)

    @property
    def terminated(self) -> NDArray[np.bool_]:
        """Rows whose episode ended by leaving the error bound or a non-finite state."""
        return self.status != kernel.STATUS_OK

    @property
    def truncated(self) -> NDArray[np.bool_]:
        """Rows that reached the scenario's duration."""
        return self.steps >= self.max_steps

    def info(self, i: int) -> dict[str, Any]:
        """``info`` of row ``i`` in physical units (float64 copies)."""
        info: dict[str, Any] = {
            "time": float(self.steps[i] * self.config.control_period),
            "pose": self.state[i, 4:7].copy(),
            "reference": self.ref_pose[i].copy(),
            "wheel_speeds": self.state[i, 0:4].copy(),
            "torque": self.torque[i].copy(),
            "disturbance": self.mean_dist[i].copy(),
            "saturated": bool(self.saturated[i]),
            "body_velocity": self.state[i, kernel.STATE_VELOCITY : kernel.STATE_VELOCITY + 3].copy(),
            "wheel_slip": self.slip[i].copy(),
            "traction_force": self.traction[i].copy(),
        }
        if self.status[i] in TERMINATION_REASONS:
            info["termination_reason"] = TERMINATION_REASONS[int(self.status[i])]
        return info
