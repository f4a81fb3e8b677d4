"""Sliding-mode control of the wheel speeds, eqs. (12)-(17) of the paper.

The inner loop makes the wheel speeds ``qdot`` follow the outer loop's reference ``qdot_d``
(:mod:`baselines.outer_loop`). The paper's sliding surface does not match its own law (17); the
consistent reading, used here, builds the sliding variable on the wheel-angle error
``e = q_d - q``, the integral of the wheel-speed error, kept in the controller's memory (the wheel
angles are not measured):

    s = (qdot_d - qdot) + Lambda (q_d - q),

and with the nominal model ``qddot = M0^-1 u - H0 qdot`` (13), ``H0 = M0^-1 D0``, asking for the
reaching law ``sdot = -lambda1 s - lambda2 sgn(s)`` (15) gives eq. (17):

    u = M0 (lambda1 s + lambda2 sgn(s) + Lambda (qdot_d - qdot) + qddot_d + H0 qdot).

``M0`` is the energy-consistent inertia matrix of :func:`mecanum_gym.scenario.robot.inertia_matrix` and
``D0 = D I`` the nominal viscous friction. The gains are the paper's, on all four wheels:
``lambda1 = 15``, ``lambda2 = 10``, ``Lambda = 10`` (each a number or four numbers). ``sgn`` is
the unit vector ``s / ||s||`` of eq. (16) by default (see :mod:`baselines.switching`).

The wheel-angle error is a forward-Euler sum of ``qdot_d - qdot`` updated after the torque is
computed; with ``anti_windup`` (default on) it is held on a row whose torque saturates at that
step, like the outer loop's integral, so that a wheel that cannot follow its reference during the
start transient does not store an angle debt to be repaid by an overshoot.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.batch import apply_matrix
from baselines.options import Option, gain
from baselines.outer_loop import OUTER_LOOP_OPTIONS, KinematicOuterLoop
from baselines.policy import ANTI_WINDUP_OPTION, ScriptedPolicy
from baselines.predictor import BELIEF_OPTIONS, MODEL_BELIEF_OPTIONS
from baselines.switching import SWITCHING_FUNCTIONS, switching_function
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.physics.layout import NUM_WHEELS
from mecanum_gym.scenario.robot import inertia_matrix
from mecanum_gym.specs import one_of, real

__all__ = ["SLIDING_MODE_OPTIONS", "SMCPolicy"]

#: Options of the sliding-mode law, shared with the NNASMC.
SLIDING_MODE_OPTIONS: dict[str, Option] = {
    "lambda1": Option(15.0, gain(NUM_WHEELS)),
    "lambda2": Option(10.0, gain(NUM_WHEELS, positive=False)),
    "Lambda": Option(10.0, gain(NUM_WHEELS)),
    "switching": Option("unit", one_of(*SWITCHING_FUNCTIONS)),
    "boundary_layer": Option(0.1, real(above=0.0)),
}


class SMCPolicy(ScriptedPolicy):
    """The paper's sliding-mode controller (17) under the shared kinematic outer loop.

    Options (besides the outer loop's ``outer_kp``, ``outer_ki``, ``outer_integral_band``, see
    :mod:`baselines.outer_loop`):

    - ``lambda1`` (15), ``lambda2`` (10, may be 0), ``Lambda`` (10): the gains of eq. (17),
      one number or four.
    - ``switching``: ``"unit"`` (eq. (16), default), ``"sign"``, ``"sat"`` or ``"tanh"``.
    - ``boundary_layer``: the width ``phi`` of ``sat`` and ``tanh``, rad/s (0.1).
    - ``anti_windup``: hold the integrators of a saturated row (True).
    - the beliefs ``model_delay``, ``model_latency`` (s, whole control periods; the law sees the
      observation predicted over them, :mod:`baselines.predictor`, with the disturbance estimate
      of time constant ``predictor_filter``, 0.01 s), ``model_time_constant`` (s;
      the predictor's motor lag, and the law's torque is commanded through its inverse,
      :meth:`~baselines.policy.ScriptedPolicy._lag_command`) and ``model_coulomb_friction`` (N m;
      the predictor's dry friction, and ``F_c sign(qdot_d)`` is added to the torque), all 0.

    :param env: a MecanumTrack env (see :func:`baselines.policy.control_context`).
    :param options: the options above.
    """

    name: ClassVar[str] = "smc"
    declared_options: ClassVar[dict[str, Option]] = {
        **OUTER_LOOP_OPTIONS,
        **SLIDING_MODE_OPTIONS,
        **ANTI_WINDUP_OPTION,
        **BELIEF_OPTIONS,
        **MODEL_BELIEF_OPTIONS,
    }

    def _build(self) -> None:
        robot = self.context.robot
        self.dt = self.context.control_period
        self.outer = KinematicOuterLoop(robot, self.dt, self.options, self.memory)
        self.inertia = inertia_matrix(robot)
        self.damping = np.asarray(np.linalg.solve(self.inertia, robot.friction * np.eye(4)), dtype=np.float64)
        self.lambda1 = np.asarray(self.options["lambda1"])
        self.lambda2 = np.asarray(self.options["lambda2"])
        self.surface = np.asarray(self.options["Lambda"])
        self.sgn = switching_function(self.options["switching"], self.options["boundary_layer"])
        self.memory.declare("wheel_angle_error", (4,))
        self.memory.declare("sliding_variable", (NUM_WHEELS,))

    @property
    def sliding_variable(self) -> NDArray[np.float64]:
        """``s`` of the last step, ``(B, 4)`` rad/s (a copy)."""
        return self.memory["sliding_variable"].copy()

    def _compensation(
        self,
        obs: DecodedObservation,
        angle_error: NDArray[np.float64],
        speed_error: NDArray[np.float64],
        qddot_d: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The model terms of (17), ``Lambda (qdot_d - qdot) + qddot_d + H0 qdot``, ``(B, 4)``."""
        return self.surface * speed_error + qddot_d + apply_matrix(self.damping, obs.wheel_speeds)

    def _learn(self, sliding: NDArray[np.float64], gate: NDArray[np.float64]) -> None:
        """Adapt to the step's sliding variable (the SMC does not adapt)."""

    def _torque(self, obs: DecodedObservation) -> NDArray[np.float64]:
        qdot_d, qddot_d = self.outer.references(obs)
        speed_error = qdot_d - obs.wheel_speeds
        angle_error = self.memory["wheel_angle_error"]
        sliding = speed_error + self.surface * angle_error
        command = (
            self.lambda1 * sliding
            + self.lambda2 * self.sgn(sliding)
            + self._compensation(obs, angle_error, speed_error, qddot_d)
        )
        torque = apply_matrix(self.inertia, command)
        coulomb = self.options["model_coulomb_friction"]
        if coulomb > 0.0:
            torque += coulomb * np.sign(qdot_d)
        torque = self._lag_command(torque)
        gate = self._integration_gate(torque)
        self._learn(sliding, gate)
        angle_error += (self.dt * gate)[:, None] * speed_error
        self.outer.integrate(obs, gate)
        self.memory["sliding_variable"][:] = sliding
        return torque
