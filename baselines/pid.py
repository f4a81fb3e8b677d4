"""A PID loop on each wheel speed, the paper's "conventional PID" inner loop.

With the wheel-speed error ``edot = qdot_d - qdot`` from the shared outer loop
(:mod:`baselines.outer_loop`), each wheel gets

    u = Kp edot + Ki int(edot) dt + Kd d(edot)/dt  [+ M0 qddot_d + D0 qdot],

the derivative by a filtered difference (:mod:`baselines.filters`, time constant
``derivative_filter``). The bracket is an optional model feed-forward (``feedforward=True``) with
the nominal inertia matrix and friction; it is off by default: the paper contrasts its model-based
SMC with a model-free PID, and a decentralised PID that knows nothing of the robot's inertia is
what that comparison means.

Default gains: ``Kp = 2.5 N m s/rad``, ``Ki = 35 N m/rad``, ``Kd = 0``, the same on every wheel.
``Kp`` is bounded by the fastest mode of the wheel dynamics, the wheels turning against each other
without moving the body: the sampled loop needs ``Kp dt / Iw < 2``. ``Ki`` sets the damping of
the body's translation, ``M s^2 + (D + Kp) s + Ki``. The reasons for these values and the sweep
behind them are on the docs' page "Controllers: PID".

The integral is a forward-Euler sum held on a saturated row with ``anti_windup`` (default on).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.batch import apply_matrix
from baselines.filters import FilteredDifference
from baselines.options import Option, gain
from baselines.outer_loop import OUTER_LOOP_OPTIONS, KinematicOuterLoop
from baselines.policy import ANTI_WINDUP_OPTION, ScriptedPolicy
from baselines.predictor import BELIEF_OPTIONS, MODEL_BELIEF_OPTIONS
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.physics.layout import NUM_WHEELS
from mecanum_gym.scenario.robot import inertia_matrix
from mecanum_gym.specs import flag, real

__all__ = ["PIDPolicy"]


class PIDPolicy(ScriptedPolicy):
    """Wheel-speed PID under the shared kinematic outer loop.

    Options (besides the outer loop's ``outer_kp``, ``outer_ki``, ``outer_integral_band``, see
    :mod:`baselines.outer_loop`):

    - ``kp`` (2.5, > 0), ``ki`` (35, >= 0), ``kd`` (0, >= 0): one number or four;
    - ``derivative_filter``: the time constant of the filtered difference, s (0.02);
    - ``feedforward``: add ``M0 qddot_d + D0 qdot`` (False);
    - ``anti_windup``: hold the integrators of a saturated row (True);
    - the beliefs ``model_delay``, ``model_latency`` (s, whole control periods, 0), over which the
      law sees the observation predicted with the nominal model (:mod:`baselines.predictor`),
      ``predictor_filter`` (0.01 s) and the predictor's ``model_time_constant`` and
      ``model_coulomb_friction`` (0; the PID's law itself has no model).

    :param env: a MecanumTrack env (see :func:`baselines.policy.control_context`).
    :param options: the options above.
    """

    name: ClassVar[str] = "pid"
    declared_options: ClassVar[dict[str, Option]] = {
        **OUTER_LOOP_OPTIONS,
        "kp": Option(2.5, gain(NUM_WHEELS)),
        "ki": Option(35.0, gain(NUM_WHEELS, positive=False)),
        "kd": Option(0.0, gain(NUM_WHEELS, positive=False)),
        "derivative_filter": Option(0.02, real(above=0.0)),
        "feedforward": Option(False, flag()),
        **ANTI_WINDUP_OPTION,
        **BELIEF_OPTIONS,
        **MODEL_BELIEF_OPTIONS,
    }

    def _build(self) -> None:
        robot = self.context.robot
        self.dt = self.context.control_period
        self.outer = KinematicOuterLoop(robot, self.dt, self.options, self.memory)
        self.kp = np.asarray(self.options["kp"])
        self.ki = np.asarray(self.options["ki"])
        self.kd = np.asarray(self.options["kd"])
        self.derivative = (
            FilteredDifference(
                "speed_error_rate", NUM_WHEELS, self.dt, self.options["derivative_filter"], self.memory
            )
            if self.kd.any()
            else None
        )
        self.inertia = inertia_matrix(robot)
        self.friction = robot.friction
        self.memory.declare("speed_error_integral", (NUM_WHEELS,))

    def _torque(self, obs: DecodedObservation) -> NDArray[np.float64]:
        qdot_d, qddot_d = self.outer.references(obs)
        speed_error = qdot_d - obs.wheel_speeds
        integral = self.memory["speed_error_integral"]
        torque = self.kp * speed_error + self.ki * integral
        if self.derivative is not None:
            torque += self.kd * self.derivative.update(speed_error)
        if self.options["feedforward"]:
            torque += apply_matrix(self.inertia, qddot_d) + self.friction * obs.wheel_speeds
        gate = self._integration_gate(torque)
        integral += (self.dt * gate)[:, None] * speed_error
        self.outer.integrate(obs, gate)
        return torque
