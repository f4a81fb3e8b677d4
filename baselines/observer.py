"""A disturbance observer of the wheel speeds at the measurements' time: ADRC's ESO, the MPC's Kalman filter.

The observer's model is the nominal wheel model (:class:`baselines.nominal_model.WheelModel`,
with the believed lag and dry friction) driven by the commands sent and by an unknown wheel torque
``d``, constant over a period:

    qdot(s) = model(qdot(s - 1), u(s - 1), u_c(s - 1), w = d),   d(s) = d(s - 1),

and each new measurement ``y`` of the wheel speeds corrects the prediction (the current-estimator
form): ``qdot_hat = qdot_minus + L_y (y - qdot_minus)``, ``d_hat = d_hat + L_d (y - qdot_minus)``.
The gains come from the controller: a bandwidth (:func:`bandwidth_gains`, ADRC's extended state
observer) or noise covariances (the MPC's steady-state Kalman filter). ``d_hat`` is the total
disturbance the model lacks (load, parameter errors, what the believed effects miss), in N m.

The observer runs when a measurement is new (:meth:`baselines.predictor.SmithPredictor.fresh`):
at a row's first step it starts from the measurement with ``d_hat = 0``; with a latency belief it
then holds until the measurements move on and steps from one measurement to the next with the
commands that acted between them (:meth:`~baselines.predictor.SmithPredictor.measurement_input`).
The predictor then carries the estimate to the step the command acts.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from baselines.batch import BatchMemory, apply_matrix
from baselines.nominal_model import WheelModel, block
from baselines.predictor import SmithPredictor
from mecanum_gym.physics.layout import NUM_WHEELS

__all__ = ["DisturbanceObserver", "bandwidth_gains", "kalman_gains"]


def bandwidth_gains(
    bandwidth: float, control_period: float, inertia: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(L_y, L_d)`` placing both poles of each wheel's observer error at ``exp(-bandwidth dt)``.

    Per wheel, with ``f = M0^-1 d`` and the model's ``qdot(s) ~ qdot(s - 1) + dt f``, the error
    dynamics of the current estimator are ``[[1 - l1, (1 - l1) dt], [-l2, 1 - l2 dt]]``, whose
    characteristic polynomial is ``(z - beta)^2`` for ``l1 = 1 - beta^2``, ``l2 = (1 - beta)^2 /
    dt``, ``beta = exp(-bandwidth dt)``: the discrete form of the ESO's ``(s + w_o)^2``.

    :param bandwidth: ``w_o``, rad/s.
    :param control_period: ``dt``, s.
    :param inertia: ``M0``, to turn ``f`` into a torque.
    """
    beta = math.exp(-bandwidth * control_period)
    l1 = 1.0 - beta * beta
    l2 = (1.0 - beta) ** 2 / control_period
    return l1 * np.eye(NUM_WHEELS), l2 * np.asarray(inertia, dtype=np.float64)


def kalman_gains(
    model: WheelModel, disturbance_noise: float, speed_noise: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(L_y, L_d)`` of the steady-state Kalman filter of the observer's model.

    The state ``(qdot, d)`` with ``d`` a random walk of standard deviation ``disturbance_noise``
    (N m) a period on each wheel, the wheel speeds measured with white noise of standard deviation
    ``speed_noise`` (rad/s); the gain ``K = P C^T (C P C^T + R)^-1`` of the current estimator, with
    ``P`` the a-priori covariance of the discrete algebraic Riccati equation (scipy).

    :param model: the nominal wheel model (its response of the speeds to the speeds and to ``d``).
    :param disturbance_noise: N m, > 0.
    :param speed_noise: rad/s, > 0.
    """
    from scipy.linalg import solve_discrete_are

    transition = model.transition
    # The state (qdot, d): the speeds' response to the speeds and to w, and d held.
    a = np.zeros((2 * NUM_WHEELS, 2 * NUM_WHEELS))
    a[block(0), block(0)] = transition[block(1), block(0)]
    a[block(0), block(1)] = transition[block(1), block(3)]
    a[block(1), block(1)] = np.eye(NUM_WHEELS)
    c = np.hstack((np.eye(NUM_WHEELS), np.zeros((NUM_WHEELS, NUM_WHEELS))))
    q = np.diag([0.0] * NUM_WHEELS + [disturbance_noise**2] * NUM_WHEELS)
    r = speed_noise**2 * np.eye(NUM_WHEELS)
    covariance = solve_discrete_are(a.T, c.T, q, r)
    gain = covariance @ c.T @ np.linalg.inv(c @ covariance @ c.T + r)
    return np.asarray(gain[block(0)], dtype=np.float64), np.asarray(gain[block(1)], dtype=np.float64)


class DisturbanceObserver:
    """Estimates of the wheel speeds and of the disturbance torque at the measurements' time, batched.

    :param name: prefix of the memory slots.
    :param predictor: the policy's predictor (its model, its commands and the measurements' timing).
    :param speed_gain: ``L_y``, 4 x 4.
    :param disturbance_gain: ``L_d``, 4 x 4, N m per rad/s.
    :param memory: the policy's memory.
    """

    def __init__(
        self,
        name: str,
        predictor: SmithPredictor,
        speed_gain: NDArray[np.float64],
        disturbance_gain: NDArray[np.float64],
        memory: BatchMemory,
    ) -> None:
        self.predictor = predictor
        self.speed_gain = np.asarray(speed_gain, dtype=np.float64)
        self.disturbance_gain = np.asarray(disturbance_gain, dtype=np.float64)
        self.memory = memory
        self._speeds = f"{name}_speeds"
        self._disturbance = f"{name}_disturbance"
        memory.declare(self._speeds, (NUM_WHEELS,))
        memory.declare(self._disturbance, (NUM_WHEELS,))

    @property
    def speeds(self) -> NDArray[np.float64]:
        """``(B, 4)`` the estimated wheel speeds at the measurement's time, rad/s."""
        return self.memory[self._speeds]

    @property
    def disturbance(self) -> NDArray[np.float64]:
        """``(B, 4)`` the estimated disturbance torque, N m."""
        return self.memory[self._disturbance]

    def update(self, measured: NDArray[np.float64]) -> None:
        """Take the measured wheel speeds ``(B, 4)`` of this step (used on the rows where they are new)."""
        speeds, disturbance = self.memory[self._speeds], self.memory[self._disturbance]
        motor, command = self.predictor.measurement_input()
        period = self.predictor.model.step(speeds=speeds, motor=motor, command=command, torque=disturbance)
        minus = period.speeds
        innovation = measured - minus
        steps = self.predictor.memory["predictor_steps"]
        first = (steps == 0.0)[:, None]
        fresh = self.predictor.fresh()[:, None] & ~first
        corrected = minus + apply_matrix(self.speed_gain, innovation)
        speeds[:] = np.where(first, measured, np.where(fresh, corrected, speeds))
        disturbance += np.where(fresh, apply_matrix(self.disturbance_gain, innovation), 0.0)
