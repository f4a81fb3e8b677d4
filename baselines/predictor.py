"""A Smith predictor: the current state from old measurements, the nominal model and the commands sent.

A controller may believe that its measurements are ``model_latency`` old and that its commands
reach the motors ``model_delay`` later (each a whole number ``L``, ``d`` of control periods; the
options of :data:`BELIEF_OPTIONS`). Nothing here reads the plant the env drew: these are beliefs,
tuned like gains.

At control step ``k`` of an episode the observation shows the measurement of step
``s = max(k - L, 0)``, and over period ``j`` the motors get the command of step ``j - d`` (zero
before the episode's first). The predictor keeps the commands it was told were sent and steps
the nominal wheel model (:class:`baselines.nominal_model.WheelModel`, with the believed lag and
dry friction) from the measured wheel speeds over periods ``s .. k - 1`` (the latency) and
``k .. k + d - 1`` (the commands in flight), all of them known. The pose is carried along: the
heading turns by ``F_w dq`` (exact), and the position moves by ``Rot(phi) (F_x, F_y) qdot``
integrated over each period by Simpson's rule on the model's states at its start, middle and end.
The controller then sees:

- the wheel speeds and the heading predicted for step ``k + d``, when its command will act;
- the pose error ``r(k + d) - p(k + d)``, the reference moved forward by ``d`` periods with its
  velocity and acceleration (``r + v T + a T^2 / 2``, ``T = d dt``), and the reference velocity
  ``v + a T``.

What the nominal model misses acts over the predicted periods too, as a wheel torque estimated at
the measurements' time. By default the predictor estimates it itself (:meth:`SmithPredictor.estimate`,
a disturbance observer): at each new measurement the torque that explains the wheel speeds'
departure from the nominal model over the last period, ``w = G_w^-1 (qdot(s) - qdot_model(s))``
(``G_w`` the model's response to a torque held over a period), low-pass filtered with the time
constant ``predictor_filter`` (0.01 s; 0 leaves it out). Without it the prediction of a robot
held against a steady disturbance drifts: the commands that hold it would accelerate the nominal
model. A controller with an estimator of its own (ADRC's observer, the MPC's Kalman filter)
hands the predictor its filtered wheel speeds and disturbance instead. With both beliefs zero the
observation passes unchanged.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.batch import BatchMemory, apply_matrix
from baselines.nominal_model import WheelModel, block
from baselines.options import Option
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.physics.layout import NUM_WHEELS
from mecanum_gym.scenario.robot import RobotParams, forward_kinematics_matrix
from mecanum_gym.specs import real

__all__ = ["BELIEF_OPTIONS", "MODEL_BELIEF_OPTIONS", "SmithPredictor", "whole_periods"]

#: The delay beliefs, options of every controller (s, whole control periods), and the time
#: constant of the predictor's disturbance estimate (s; 0 leaves disturbances out of the prediction).
BELIEF_OPTIONS: dict[str, Option] = {
    "model_delay": Option(0.0, real(at_least=0.0)),
    "model_latency": Option(0.0, real(at_least=0.0)),
    "predictor_filter": Option(0.01, real(at_least=0.0)),
}

#: The model beliefs of the model-based controllers: the motor lag (s) and dry friction (N m).
MODEL_BELIEF_OPTIONS: dict[str, Option] = {
    "model_time_constant": Option(0.0, real(at_least=0.0)),
    "model_coulomb_friction": Option(0.0, real(at_least=0.0)),
}

#: Relative tolerance of "a whole number of control periods".
_PERIOD_TOLERANCE = 1e-9


def whole_periods(options: dict[str, Any], name: str, control_period: float) -> int:
    """The option ``name`` (s) as a whole number of control periods.

    :raises ValueError: naming the option, if it is not a whole number of periods.
    """
    value = options.get(name, 0.0)
    periods = value / control_period
    if abs(periods - round(periods)) > _PERIOD_TOLERANCE * max(1.0, periods):
        raise ValueError(
            f"option {name!r} must be a whole number of control periods ({control_period} s), got {value!r}"
        )
    return round(periods)


class SmithPredictor:
    """The state at the step a command acts, predicted from old measurements; batched, per-row memory.

    :param robot: the nominal robot.
    :param control_period: ``dt``, s.
    :param options: the controller's options: ``model_delay`` and ``model_latency``, and, if the
        controller is model-based, ``model_time_constant`` and ``model_coulomb_friction``.
    :param memory: the policy's memory, where the predictor declares its buffers.
    :param keep_commands: keep the commands sent even without a belief that needs them (for a
        controller's estimator, :meth:`measurement_input`).
    :raises ValueError: a delay or latency that is not a whole number of control periods.
    """

    def __init__(
        self,
        robot: RobotParams,
        control_period: float,
        options: dict[str, Any],
        memory: BatchMemory,
        keep_commands: bool = False,
    ) -> None:
        self.keep_commands = keep_commands
        self.dt = control_period
        self.delay = whole_periods(options, "model_delay", control_period)
        self.latency = whole_periods(options, "model_latency", control_period)
        self.model = WheelModel(
            robot,
            control_period,
            options.get("model_time_constant", 0.0),
            options.get("model_coulomb_friction", 0.0),
        )
        self.forward = forward_kinematics_matrix(robot)
        #: ``G_w^-1``: the torque held over a period from the change of the wheel speeds it makes.
        self.torque_from_speeds = np.asarray(
            np.linalg.inv(self.model.transition[block(1), block(3)]), dtype=np.float64
        )
        filter_time = options.get("predictor_filter", 0.0)
        self.filter_gain = control_period / (filter_time + control_period) if filter_time > 0.0 else 0.0
        self.memory = memory
        # commands[:, i] is the command of step k - 1 - i; motor[:, i] the motor torque at step k - i.
        memory.declare("predictor_commands", (self.latency + self.delay + 1, NUM_WHEELS))
        memory.declare("predictor_motor", (self.latency + 2, NUM_WHEELS))
        memory.declare("predictor_steps", ())
        memory.declare("predictor_previous_speeds", (NUM_WHEELS,))
        memory.declare("predictor_disturbance", (NUM_WHEELS,))
        #: ``(B, 4)`` the motor torque believed at the step the last command acts (set by :meth:`predict`).
        self.motor_torque: NDArray[np.float64] | None = None

    @property
    def active(self) -> bool:
        """Whether the observation is predicted (a delay or latency belief), else passed as it is."""
        return self.delay + self.latency > 0

    @property
    def tracking(self) -> bool:
        """Whether the predictor keeps the commands (it predicts, keeps a believed lag, or is asked to)."""
        return self.active or self.model.lag or self.keep_commands

    def fresh(self) -> NDArray[np.bool_]:
        """``(B,)``: the rows whose measurement is new at this step (the first, or one after ``L``)."""
        steps = self.memory["predictor_steps"]
        return (steps == 0.0) | (steps > self.latency)

    def measurement_input(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The motor torque at the measurement before this one and the command held after it.

        ``(u(s - 1), u_c(s - 1))``, each ``(B, 4)``: what moved the wheels from the previous
        measurement to this one (for an estimator that runs at the measurements' time).
        """
        return (
            self.memory["predictor_motor"][:, self.latency + 1],
            self.memory["predictor_commands"][:, self.latency + self.delay],
        )

    def measurement_motor(self) -> NDArray[np.float64]:
        """The motor torque at this step's measurement, ``(B, 4)``."""
        steps = self.memory["predictor_steps"].astype(np.int64)
        back = np.minimum(steps, self.latency)
        return self.memory["predictor_motor"][np.arange(steps.shape[0]), back]

    @property
    def disturbance(self) -> NDArray[np.float64]:
        """``(B, 4)`` the disturbance torque estimated by :meth:`estimate`, N m."""
        return self.memory["predictor_disturbance"]

    def estimate(self, obs: DecodedObservation) -> None:
        """Update the disturbance estimate of the rows with a new measurement (see the module docstring)."""
        if self.filter_gain == 0.0 or not self.active:
            return
        previous = self.memory["predictor_previous_speeds"]
        estimate = self.memory["predictor_disturbance"]
        speeds = obs.wheel_speeds
        motor, command = self.measurement_input()
        nominal = self.model.step(
            speeds=previous, motor=motor, command=command, torque=np.zeros_like(speeds)
        ).speeds
        explained = apply_matrix(self.torque_from_speeds, speeds - nominal)
        steps = self.memory["predictor_steps"]
        gain = np.where(steps > self.latency, self.filter_gain, 0.0)[:, None]
        estimate += gain * (explained - estimate)
        fresh = self.fresh()[:, None]
        previous[:] = np.where(fresh, speeds, previous)

    def predict(
        self,
        obs: DecodedObservation,
        speeds: NDArray[np.float64] | None = None,
        disturbance: NDArray[np.float64] | None = None,
    ) -> DecodedObservation:
        """The observation as of the step the next command acts (``obs`` itself if not :attr:`active`).

        :param obs: the observation of this step.
        :param speeds: the wheel speeds at the measurement's time to start from (default: measured).
        :param disturbance: a wheel torque acting over the predicted periods, ``(B, 4)`` N m.
        """
        motor = self.measurement_motor()
        if not self.active:
            self.motor_torque = motor
            return obs
        steps = self.memory["predictor_steps"]
        commands = self.memory["predictor_commands"]
        qdot = obs.wheel_speeds if speeds is None else speeds
        torque = np.zeros_like(qdot) if disturbance is None else disturbance
        heading = obs.heading.copy()
        moved = np.zeros((qdot.shape[0], 2))
        # Period j = k - m of the latency (rows with k >= m), then period k + i of the delay.
        periods: list[tuple[int, NDArray[np.bool_] | None]]
        periods = [(m - 1 + self.delay, steps >= m) for m in range(self.latency, 0, -1)]
        periods += [(self.delay - 1 - i, None) for i in range(self.delay)]
        for index, rows in periods:
            period = self.model.step(speeds=qdot, motor=motor, command=commands[:, index], torque=torque)
            turn = apply_matrix(self.forward[2:3], np.stack((period.half_turned, period.turned), axis=1))
            step = self._displacement(heading, (qdot, period.half_speeds, period.speeds), turn[:, :, 0])
            if rows is None:
                qdot, motor, heading, moved = (
                    period.speeds,
                    period.motor,
                    heading + turn[:, 1, 0],
                    moved + step,
                )
            else:
                keep = rows[:, None]
                qdot = np.where(keep, period.speeds, qdot)
                motor = np.where(keep, period.motor, motor)
                heading = np.where(rows, heading + turn[:, 1, 0], heading)
                moved = np.where(keep, moved + step, moved)
        self.motor_torque = motor
        ahead = self.delay * self.dt
        ref_shift = obs.ref_velocity * ahead + 0.5 * obs.ref_acceleration * ahead**2
        error = obs.pose_error + ref_shift
        error[:, 0:2] -= moved
        error[:, 2] = np.mod(error[:, 2] - (heading - obs.heading) + math.pi, 2.0 * math.pi) - math.pi
        return DecodedObservation(
            pose_error=error,
            heading=heading,
            ref_velocity=obs.ref_velocity + obs.ref_acceleration * ahead,
            ref_acceleration=obs.ref_acceleration,
            wheel_speeds=qdot,
        )

    def _displacement(
        self,
        heading: NDArray[np.float64],
        speeds: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
        turn: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The world displacement over a period by Simpson's rule, ``(B, 2)`` m.

        :param heading: the heading at the period's start.
        :param speeds: the wheel speeds at its start, middle and end.
        :param turn: ``(B, 2)`` the heading turned by its middle and by its end.
        """
        weights = (1.0, 4.0, 1.0)
        headings = (heading, heading + turn[:, 0], heading + turn[:, 1])
        total = np.zeros((heading.shape[0], 2))
        for weight, phi, qdot in zip(weights, headings, speeds, strict=True):
            body = apply_matrix(self.forward[0:2], qdot)
            cos, sin = np.cos(phi), np.sin(phi)
            total[:, 0] += weight * (cos * body[:, 0] - sin * body[:, 1])
            total[:, 1] += weight * (sin * body[:, 0] + cos * body[:, 1])
        return total * (self.dt / 6.0)

    def record(self, command: NDArray[np.float64]) -> None:
        """Keep the command sent at this step, ``(B, 4)`` N m, and advance the believed motor torque."""
        commands = self.memory["predictor_commands"]
        motor = self.memory["predictor_motor"]
        commands[:, 1:] = commands[:, :-1]
        commands[:, 0] = command
        applied = commands[:, self.delay]
        if self.model.lag:
            zero = np.zeros_like(applied)
            new_motor = self.model.step(speeds=zero, motor=motor[:, 0], command=applied, torque=zero).motor
        else:
            new_motor = applied
        motor[:, 1:] = motor[:, :-1]
        motor[:, 0] = new_motor
        steps = self.memory["predictor_steps"]
        steps += 1.0
