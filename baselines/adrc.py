"""Linear active disturbance rejection control (ADRC) of each wheel, under the shared kinematic outer loop.

Per wheel, the plant is taken as ``qddot = M0^-1 (u - D0 qdot - F_c sign(qdot)) + f``: the nominal
model of :mod:`baselines.nominal_model` (with the believed lag and dry friction) and a total
disturbance ``f`` that lumps everything else (load, parameter errors, coupling the model lacks).
An extended state observer (:class:`baselines.observer.DisturbanceObserver` with
:func:`~baselines.observer.bandwidth_gains`) estimates the wheel speeds and ``d = M0 f`` from the
measured speeds, its two poles per wheel at ``exp(-w_o dt)`` (bandwidth parameterisation,
``observer_bandwidth = w_o``). The law is a PD on the estimates, in the wheel-angle error
``e = q_d - q`` (the integral of the speed error, kept in memory as in :mod:`baselines.smc`), with
the estimated disturbance cancelled:

    u = M0 (qddot_d + k_d (qdot_d - qdot_hat) + k_p e - f_hat) + D0 qdot_hat + F_c sign(qdot_d),

``k_p = w_c^2``, ``k_d = 2 w_c`` (``controller_bandwidth = w_c``): with ``f_hat = f`` each wheel's
angle error obeys ``(s + w_c)^2 e = 0``. Per wheel, not per body axis: the paper's disturbance is a
torque on each wheel, and the shared outer loop keeps the comparison with the paper's inner loops
on one footing.

With a latency or delay belief the observer runs at the measurements' time and the
:class:`~baselines.predictor.SmithPredictor` carries its estimates, the disturbance included, to
the step the command acts; with a believed lag the torque is commanded through the lag's inverse
(:meth:`~baselines.policy.ScriptedPolicy._lag_command`). The observer sees the commands as sent,
after saturation, which is ADRC's own anti-windup; ``anti_windup`` also holds the angle error and
the outer loop's integral on a saturated row.

Defaults: ``controller_bandwidth = 12 rad/s`` (between the SMC's surface and reaching rates, 10
and 15 1/s, a factor 3 above the outer loop's 4 1/s), ``observer_bandwidth = 60 rad/s`` (five
times ``w_c``, ``beta = 0.55`` at 10 ms). The measurements behind them are on the docs page
Controllers > ADRC.
"""

from __future__ import annotations

from dataclasses import replace
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.batch import apply_matrix
from baselines.observer import DisturbanceObserver, bandwidth_gains
from baselines.options import Option
from baselines.outer_loop import OUTER_LOOP_OPTIONS, KinematicOuterLoop
from baselines.policy import ANTI_WINDUP_OPTION, ScriptedPolicy
from baselines.predictor import BELIEF_OPTIONS, MODEL_BELIEF_OPTIONS
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.physics.layout import NUM_WHEELS
from mecanum_gym.specs import real

__all__ = ["ADRCPolicy"]


class ADRCPolicy(ScriptedPolicy):
    """Linear ADRC on each wheel speed under the shared kinematic outer loop.

    Options (besides the outer loop's ``outer_kp``, ``outer_ki``, ``outer_integral_band``, see
    :mod:`baselines.outer_loop`):

    - ``controller_bandwidth`` (12 rad/s): ``w_c`` of the PD law;
    - ``observer_bandwidth`` (60 rad/s): ``w_o`` of the extended state observer;
    - ``anti_windup``: hold the angle error and the outer integral of a saturated row (True);
    - the beliefs ``model_delay``, ``model_latency`` (s, whole control periods),
      ``model_time_constant`` (s) and ``model_coulomb_friction`` (N m), all 0
      (:mod:`baselines.predictor`); ``predictor_filter`` is not used (the observer estimates).

    :param env: a MecanumTrack env (see :func:`baselines.policy.control_context`).
    :param options: the options above.
    """

    name: ClassVar[str] = "adrc"
    estimates: ClassVar[bool] = True
    declared_options: ClassVar[dict[str, Option]] = {
        **OUTER_LOOP_OPTIONS,
        "controller_bandwidth": Option(12.0, real(above=0.0)),
        "observer_bandwidth": Option(60.0, real(above=0.0)),
        **ANTI_WINDUP_OPTION,
        **BELIEF_OPTIONS,
        **MODEL_BELIEF_OPTIONS,
    }

    def _build(self) -> None:
        robot = self.context.robot
        self.dt = self.context.control_period
        self.outer = KinematicOuterLoop(robot, self.dt, self.options, self.memory)
        model = self.predictor.model
        self.inertia = model.inertia
        self.friction = robot.friction
        self.observer = DisturbanceObserver(
            "eso",
            self.predictor,
            *bandwidth_gains(self.options["observer_bandwidth"], self.dt, model.inertia),
            self.memory,
        )
        wc = self.options["controller_bandwidth"]
        self.kp, self.kd = wc * wc, 2.0 * wc
        self.memory.declare("wheel_angle_error", (NUM_WHEELS,))

    @property
    def disturbance(self) -> NDArray[np.float64]:
        """``(B, 4)`` the observer's total disturbance torque, N m (a copy)."""
        return self.observer.disturbance.copy()

    def _predicted(self, obs: DecodedObservation) -> DecodedObservation:
        self.observer.update(obs.wheel_speeds)
        speeds, disturbance = self.observer.speeds, self.observer.disturbance
        if not self.predictor.active:
            self.predictor.predict(obs)  # the motor torque of this step, for the lag's inverse
            return replace(obs, wheel_speeds=speeds.copy())
        return self.predictor.predict(obs, speeds=speeds, disturbance=disturbance)

    def _torque(self, obs: DecodedObservation) -> NDArray[np.float64]:
        qdot_d, qddot_d = self.outer.references(obs)
        speeds = obs.wheel_speeds
        speed_error = qdot_d - speeds
        angle_error = self.memory["wheel_angle_error"]
        acceleration = qddot_d + self.kd * speed_error + self.kp * angle_error
        torque = apply_matrix(self.inertia, acceleration) - self.observer.disturbance + self.friction * speeds
        coulomb = self.options["model_coulomb_friction"]
        if coulomb > 0.0:
            torque += coulomb * np.sign(qdot_d)
        torque = self._lag_command(torque)
        gate = self._integration_gate(torque)
        angle_error += (self.dt * gate)[:, None] * speed_error
        self.outer.integrate(obs, gate)
        return torque
