"""The wheel-speed MPC's quadratic program, condensed: the Hessian once, the linear term per step.

The prediction runs on the state ``s = (e, qdot, u)``: the wheel-angle error ``e = q_d - q``, the
wheel speeds and the motor torque (a state with a believed lag; the last command without one),
stepped by the nominal wheel model's exact discretisation
(:class:`baselines.nominal_model.WheelModel`, ``T``):

    e' = e + dt r_0 + dt^2 (i + 1/2) a - dq,   (dq, qdot', u') = T (qdot, u, u_c, w_i),

over ``N`` periods ``i = 0 .. N - 1`` with the command ``u_c = U_i``, the wheel-speed reference of
the outer loop extrapolated as ``r(t) = r_0 + a t`` (``r_0 = qdot_d``, ``a = qddot_d``) and a
known wheel torque ``w_i`` (the estimated disturbance and the believed dry friction
``-F_c sign(r(t_i + dt / 2))``). The cost is

    sum_{i=1}^{N-1} (e_i^T Q_e e_i + (qdot_i - r_i)^T Q_v (qdot_i - r_i)) + x_N^T P x_N
        + sum_{i=0}^{N-1} (U_i - U_ss,i)^T R (U_i - U_ss,i),

with ``Q_e = angle_weight I``, ``Q_v = speed_weight I``, the effort measured as the wheel
acceleration it asks beyond the steady torque, ``R = M0^-T M0^-1`` with ``U_ss,i = M0 a + D0
r(t_i + dt / 2) - w_i``, and the terminal deviation ``x_N = (e_N, qdot_N - r_N, u_N - U_ss,N-1)``
weighed by the solution ``P`` of the discrete algebraic Riccati equation of ``(A, B, diag(Q_e, Q_v,
0), R)``, so that without active constraints the plan is the infinite-horizon LQR's. Everything is
linear in ``U`` and in ``z = (s_0, r_0, a, w_0 .. w_N-1)``; the cost is ``U^T H U / 2 + (G z)^T U``
plus a constant, ``H`` and ``G`` built once by stepping the recursion with unit inputs. ``H`` is
positive definite, so where ``-H^-1 G z`` is within the bounds it is the solution (the KKT
conditions hold with zero multipliers).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from baselines.batch import apply_matrix
from baselines.nominal_model import WheelModel, block, blocks
from mecanum_gym.physics.layout import NUM_WHEELS

__all__ = ["WheelSpeedQP"]

#: The size of the prediction's state ``s = (e, qdot, u)``: three wheel blocks.
_STATE_SIZE = 3 * NUM_WHEELS


class WheelSpeedQP:
    """The condensed QP of the wheel-speed MPC (see the module docstring).

    :param model: the nominal wheel model with the believed lag (its ``transition`` matrix).
    :param horizon: ``N``, periods.
    :param angle_weight: ``Q_e``, (rad/s^2)^2 per rad^2.
    :param speed_weight: ``Q_v``, (rad/s^2)^2 per (rad/s)^2.
    """

    def __init__(self, model: WheelModel, horizon: int, angle_weight: float, speed_weight: float) -> None:
        from scipy.linalg import solve_discrete_are

        self.horizon = horizon
        self.dt = model.dt
        t = model.transition
        eye = np.eye(NUM_WHEELS)
        a = np.zeros((_STATE_SIZE, _STATE_SIZE))
        a[block(0), block(0)] = eye
        a[block(0), blocks(1, 3)] = -t[block(0), blocks(0, 2)]
        a[blocks(1, 3), blocks(1, 3)] = t[blocks(1, 3), blocks(0, 2)]
        b = np.vstack((-t[block(0), block(2)], t[blocks(1, 3), block(2)]))
        e = np.vstack((-t[block(0), block(3)], t[blocks(1, 3), block(3)]))
        self.a, self.b, self.e = a, b, e
        self.inertia = model.inertia
        self.damping = model.damping
        minv = model.inverse_inertia
        self.effort = minv.T @ minv
        self.stage = np.diag([angle_weight] * NUM_WHEELS + [speed_weight] * NUM_WHEELS + [0.0] * NUM_WHEELS)
        self.terminal = solve_discrete_are(a, b, self.stage, self.effort)
        n = horizon
        inputs = (5 + n) * NUM_WHEELS  # z = (s_0, r_0, a, w_0 .. w_{N-1})
        gamma = np.stack([self._deviations(np.zeros(inputs), u) for u in np.eye(NUM_WHEELS * n)], axis=1)
        zs = np.stack([self._deviations(z, np.zeros(NUM_WHEELS * n)) for z in np.eye(inputs)], axis=1)
        zu = np.stack([self._steady(z) for z in np.eye(inputs)], axis=1)
        weights = np.zeros((_STATE_SIZE * n, _STATE_SIZE * n))
        for i in range(n):
            rows = blocks(3 * i, 3 * i + 3)  # the deviation at step i + 1
            weights[rows, rows] = self.terminal if i == n - 1 else self.stage
        effort = np.kron(np.eye(n), self.effort)
        #: ``H`` (4N x 4N), the Hessian of the cost in ``U``.
        self.hessian = 2.0 * (gamma.T @ weights @ gamma + effort)
        #: ``G`` (4N x (20 + 4N)): the linear term is ``G z``.
        self.linear = 2.0 * (gamma.T @ weights @ zs - effort @ zu)
        #: ``-H^-1`` (4N x 4N): the plan ``-H^-1 G z`` is the QP's solution when it is within the bounds.
        self.unconstrained = np.asarray(-np.linalg.inv(self.hessian), dtype=np.float64)

    def _split(self, z: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        n = self.horizon
        return z[blocks(0, 3)], z[block(3)], z[block(4)], z[blocks(5, 5 + n)].reshape(n, NUM_WHEELS)

    def _steady(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """``U_ss``, stacked, from ``z``."""
        _, r0, acc, w = self._split(z)
        mid = (np.arange(self.horizon) + 0.5)[:, None] * self.dt
        return (self.inertia @ acc + self.damping * (r0 + mid * acc) - w).ravel()

    def _deviations(self, z: NDArray[np.float64], plan: NDArray[np.float64]) -> NDArray[np.float64]:
        """The predicted deviations ``(e_i, qdot_i - r_i, u_i - U_ss,i-1)``, ``i = 1 .. N``, stacked."""
        s, r0, acc, w = self._split(z)
        steady = self._steady(z).reshape(self.horizon, NUM_WHEELS)
        plan = plan.reshape(self.horizon, NUM_WHEELS)
        dt = self.dt
        out = []
        for i in range(self.horizon):
            drift = np.zeros(_STATE_SIZE)
            drift[block(0)] = dt * r0 + dt * dt * (i + 0.5) * acc
            s = self.a @ s + self.b @ plan[i] + self.e @ w[i] + drift
            out.append(
                np.concatenate((s[block(0)], s[block(1)] - r0 - (i + 1) * dt * acc, s[block(2)] - steady[i]))
            )
        return np.concatenate(out)

    def linear_term(
        self,
        state: NDArray[np.float64],
        *,
        speed_reference: NDArray[np.float64],
        acceleration_reference: NDArray[np.float64],
        torques: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """``G z`` of every row, ``(B, 4N)``.

        :param state: ``s_0 = (e, qdot, u)``, ``(B, 12)``.
        :param speed_reference: ``r_0``, ``(B, 4)``.
        :param acceleration_reference: ``a``, ``(B, 4)``.
        :param torques: ``w_0 .. w_{N-1}``, ``(B, N, 4)``.
        """
        batch = state.shape[0]
        z = np.concatenate(
            (state, speed_reference, acceleration_reference, torques.reshape(batch, -1)), axis=-1
        )
        return apply_matrix(self.linear, z)
