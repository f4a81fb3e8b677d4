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
A decentralised gain acts on all modes of the wheel dynamics at once. The fastest mode, the wheels
turning against each other without moving the body (inertia ``Iw = 0.029 kg m^2``), bounds ``Kp``:
the sampled loop needs ``Kp dt / Iw < 2``, and ``Kp = 2.5`` keeps it at 0.86 (1.08 for the lightest
wheel of the ``randomized`` box), a margin of two. ``Ki`` then sets the damping of the body's
translation (inertia ``m R^2 / 4 + Iw = 0.227 kg m^2``): ``M s^2 + (D + Kp) s + Ki`` has
``zeta = 0.51`` and decays at 6.4 1/s with ``Ki = 35``. A larger ``Ki`` rejects the paper's
disturbance better but is less damped (``Ki = 100``: ``zeta = 0.30``), degrades first on a heavier
robot than the model (``heavy_payload``) and makes the loop oscillate from ``Ki`` of about 200 on
(with ``Kp = 2.5``); the default asks for ``zeta >= 0.5``, which keeps ``Ki`` about five times
below that edge, the margin the NNASMC's adaptation gain keeps too. ``baselines/README.md`` has the
sweep, and the finding that a PID tuned near its edge beats the SMC at the paper's gains. A
derivative term does not help (each mode is first order) and is left at 0.

The integral is a forward-Euler sum held on a saturated row with ``anti_windup`` (default on).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.batch import apply_matrix
from baselines.filters import FilteredDifference
from baselines.options import Option, flag, gain, number
from baselines.outer_loop import OUTER_LOOP_OPTIONS, KinematicOuterLoop
from baselines.policy import ANTI_WINDUP_OPTION, ScriptedPolicy
from mecanum_gym.observation import DecodedObservation
from mecanum_gym.robot import inertia_matrix

__all__ = ["PIDPolicy"]


class PIDPolicy(ScriptedPolicy):
    """Wheel-speed PID under the shared kinematic outer loop.

    Options (besides the outer loop's ``outer_kp``, ``outer_ki``):

    - ``kp`` (2.5, > 0), ``ki`` (35, >= 0), ``kd`` (0, >= 0): one number or four;
    - ``derivative_filter``: the time constant of the filtered difference, s (0.02);
    - ``feedforward``: add ``M0 qddot_d + D0 qdot`` (False);
    - ``anti_windup``: hold the integrators of a saturated row (True).

    :param env: a MecanumTrack env (see :func:`baselines.policy.control_context`).
    :param options: the options above.
    """

    name: ClassVar[str] = "pid"
    declared_options: ClassVar[dict[str, Option]] = {
        **OUTER_LOOP_OPTIONS,
        "kp": Option(2.5, gain(4)),
        "ki": Option(35.0, gain(4, positive=False)),
        "kd": Option(0.0, gain(4, positive=False)),
        "derivative_filter": Option(0.02, number()),
        "feedforward": Option(False, flag()),
        **ANTI_WINDUP_OPTION,
    }

    def _build(self) -> None:
        robot = self.context.robot
        self.dt = self.context.control_period
        self.outer = KinematicOuterLoop(robot, self.dt, self.options, self.memory)
        self.kp = np.asarray(self.options["kp"])
        self.ki = np.asarray(self.options["ki"])
        self.kd = np.asarray(self.options["kd"])
        self.derivative = (
            FilteredDifference("speed_error_rate", 4, self.dt, self.options["derivative_filter"], self.memory)
            if self.kd.any()
            else None
        )
        self.inertia = inertia_matrix(robot)
        self.friction = robot.friction
        self.memory.declare("speed_error_integral", (4,))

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
