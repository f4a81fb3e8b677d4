"""The kinematic outer loop shared by the three controllers: pose error to wheel-speed reference.

The paper (section 3) closes a kinematic PID loop on the pose and hands the wheel-speed reference
to the inner loop (PID, SMC or NNASMC); it gives neither the law nor its gains. Here, with the
world-frame pose error ``e = p_d - p`` of the observation (``x_d - x``, ``y_d - y``, wrapped
``phi_d - phi``):

- world velocity command ``v_w = pdot_d + Kp e + Ki int(e) dt`` (reference feed-forward plus a
  PI term; no derivative term, the inner loop's wheel-speed tracking already damps the motion);
- body velocity command ``v_b = Rot(phi)^T v_w`` with the measured heading: eq. (5) is written in
  the robot frame, and the paper, whose reference keeps ``phi = 0``, leaves this rotation out;
- wheel-speed reference ``qdot_d = J v_b``, eq. (5), with the nominal ``J``;
- wheel-acceleration reference ``qddot_d = J dv_b/dt``, analytic (no filtered difference):
  ``dv_w/dt = pddot_d + Kp edot + Ki e`` with ``edot = pdot_d - Rot(phi) F qdot`` from the
  measured wheel speeds (eq. (6)), and ``dv_b/dt = Rot(phi)^T dv_w/dt + w (v_b,y, -v_b,x, 0)``
  where ``w`` is the measured yaw rate, the derivative of ``Rot(phi)^T`` along the motion.

Default gains: ``Kp = 4 1/s`` and ``Ki = 4 1/s^2`` on ``x``, ``y`` and ``phi``: if the inner loop
tracked exactly, the error would obey ``eddot + Kp edot + Ki e = 0``, a double pole at -2 1/s
(critical damping, ``Ki = Kp^2 / 4``). They are shared by all three controllers, so that the
comparison is of the inner loops alone. The integral term is there for offsets that the inner
loops cannot see, such as a wheel radius off the nominal one. Why these values: the sweep on
the docs' page "Controllers".

The integral is a forward-Euler sum, updated after the torque is computed, and conditional in two
ways. It holds on rows whose torque saturated at that step when the policy's anti-windup is on.
And it only takes the components of the error within ``outer_integral_band`` (2 cm, 2 cm,
0.02 rad; "integral separation"): the proportional term alone brings a large error down, and the
integral, which is there for small persistent offsets, is not charged by the approach. A band
larger than any error turns the separation off.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.batch import BatchMemory, apply_matrix, sum_last
from baselines.options import Option, gain
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.scenario.robot import RobotParams, forward_kinematics_matrix, inverse_kinematics_matrix

__all__ = ["OUTER_LOOP_OPTIONS", "KinematicOuterLoop"]

#: The outer loop's options, common to every controller.
OUTER_LOOP_OPTIONS: dict[str, Option] = {
    "outer_kp": Option(4.0, gain(3)),
    "outer_ki": Option(4.0, gain(3, positive=False)),
    "outer_integral_band": Option((0.02, 0.02, 0.02), gain(3)),
}


def _rotation_parts() -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """``(C, S, E)`` with ``Rot(phi) = cos(phi) C + sin(phi) S + E`` on ``(x, y, phi)`` vectors."""
    cos_part = np.diag([1.0, 1.0, 0.0])
    sin_part = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    rest = np.diag([0.0, 0.0, 1.0])
    return cos_part, sin_part, rest


def _interleave(parts: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Stack three ``(m, n)`` matrices as ``(3 m, n)`` with row ``3 i + k`` the row ``i`` of part ``k``."""
    return np.stack(parts, axis=1).reshape(-1, parts[0].shape[1])


class KinematicOuterLoop:
    """The pose loop: wheel-speed and wheel-acceleration references from an observation.

    ``Rot(phi) = cos(phi) C + sin(phi) S + E`` is split into constant matrices once, so that
    ``J Rot(phi)^T`` and ``Rot(phi) F`` are a product by a constant matrix followed by a weighted
    sum of its three parts with the weights ``(cos(phi), sin(phi), 1)`` of each row.

    :param robot: the nominal robot (for ``J`` and ``F``).
    :param control_period: the integration step of ``int(e) dt``, s.
    :param options: the effective options, with ``outer_kp``, ``outer_ki`` and
        ``outer_integral_band`` (3 values each, for ``x``, ``y``, ``phi``).
    :param memory: the policy's memory, where the loop declares its integral.
    """

    def __init__(
        self, robot: RobotParams, control_period: float, options: dict[str, Any], memory: BatchMemory
    ) -> None:
        jacobian = inverse_kinematics_matrix(robot)
        forward = forward_kinematics_matrix(robot)
        parts = _rotation_parts()
        # J Rot^T = cos J C^T + sin J S^T + J E^T, and Rot F = cos C F + sin S F + E F.
        self.to_wheels = _interleave([jacobian @ part.T for part in parts])
        self.to_world = _interleave([part @ forward for part in parts])
        # P v = (v_y, -v_x, 0) = -S v, and d/dt Rot(phi)^T v = w Rot(phi)^T P v.
        self.quarter_turn = -parts[1]
        self.dt = control_period
        self.kp = np.asarray(options["outer_kp"], dtype=np.float64)
        self.ki = np.asarray(options["outer_ki"], dtype=np.float64)
        self.band = np.asarray(options["outer_integral_band"], dtype=np.float64)
        self.memory = memory
        memory.declare("pose_error_integral", (3,))

    def references(self, obs: DecodedObservation) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(qdot_d, qddot_d)``, each ``(B, 4)``, rad/s and rad/s^2."""
        batch = obs.heading.shape[0]
        weights = np.ones((batch, 1, 3))
        weights[:, 0, 0] = np.cos(obs.heading)
        weights[:, 0, 1] = np.sin(obs.heading)
        e = obs.pose_error
        v_w = obs.ref_velocity + self.kp * e + self.ki * self.memory["pose_error_integral"]
        world = apply_matrix(self.to_world, obs.wheel_speeds).reshape(batch, 3, 3)
        yaw_rate = world[:, 2, 2:3]
        e_dot = obs.ref_velocity - sum_last(world * weights)
        a_w = obs.ref_acceleration + self.kp * e_dot + self.ki * e
        a_w += yaw_rate * apply_matrix(self.quarter_turn, v_w)
        commands = np.concatenate((v_w, a_w), axis=-1).reshape(batch, 2, 3)
        wheels = apply_matrix(self.to_wheels, commands).reshape(batch, 2, 4, 3)
        wheels = sum_last(wheels * weights[:, None])
        return wheels[:, 0], wheels[:, 1]

    def integrate(self, obs: DecodedObservation, gate: NDArray[np.float64]) -> None:
        """Add ``dt e`` to the integral of the rows where ``gate`` is 1 (0 holds it), within the band."""
        integral = self.memory["pose_error_integral"]
        e = obs.pose_error
        integral += (self.dt * gate)[:, None] * np.where(np.abs(e) <= self.band, e, 0.0)
