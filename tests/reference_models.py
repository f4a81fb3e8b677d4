"""Reference models of the robot written independently of the package, for the tests only.

Everything here is derived in the world frame from the geometry of the wheels and rollers
(``shared/paper/NOTES.md``, last section), not from the kinematic matrices ``J`` and ``F``:

- wheel ``i`` at ``(sx_i W, sy_i L)`` in the body frame, signs ``(+,+), (-,+), (-,-), (+,-)``;
- roller axis (the only direction along which the ground pushes the roller) ``e_i``:
  ``(-1, 1)/sqrt2, (1, 1)/sqrt2, (-1, 1)/sqrt2, (1, 1)/sqrt2``;
- each wheel rolls along the body's ``+y`` with rim speed ``R theta_dot_i``.

:func:`rigid_rhs` is the body on rollers that never slip, with the four no-slip constraints kept as
constraints and eliminated by Lagrange multipliers (Lagrange-d'Alembert with the constant, diagonal
mass matrix of the world-frame coordinates). :func:`slip_rhs` is the body and four free wheels with
the contact forces written out. Both are integrated with scipy's ``solve_ivp`` at tight tolerance.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from mecanum_gym.scenario.robot import RobotParams

GRAVITY = 9.81
WHEEL_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
ROLLER_AXES = np.array([[-1.0, 1.0], [1.0, 1.0], [-1.0, 1.0], [1.0, 1.0]]) / math.sqrt(2.0)
FORWARD = np.array([0.0, 1.0])

Torque = Callable[[float], NDArray[np.float64]]


def wheel_positions(robot: RobotParams) -> NDArray[np.float64]:
    """Body-frame positions of the four contact points, ``(4, 2)``, m."""
    return WHEEL_SIGNS * np.array([robot.half_width, robot.half_length])


def rotation(phi: float) -> NDArray[np.float64]:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


def cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def static_normal_loads(robot: RobotParams, com: Sequence[float] = (0.0, 0.0)) -> NDArray[np.float64]:
    """The least-norm wheel loads that balance the weight at body-frame point ``com``, N.

    Four supports and three equilibrium equations (vertical force, two moments): the least-norm
    solution is that of a rigid chassis on four equal springs.
    """
    pos = wheel_positions(robot)
    a = np.vstack([np.ones(4), pos[:, 0], pos[:, 1]])
    weight = robot.mass * GRAVITY
    b = weight * np.array([1.0, com[0], com[1]])
    return np.linalg.lstsq(a, b, rcond=None)[0]


def constraint_matrix(robot: RobotParams, phi: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``A(phi)`` (4 x 7) with ``A nu = 0`` the no-slip constraints on ``nu = (Xd, Yd, phid, thetad)``.

    Also returns ``dA/dphi``. Row ``i``: the contact point's velocity along the roller axis equals
    the rim's, ``e_i^w . (Pdot + phid * Rot(phi) (-b_i, a_i)) = R thetad_i (e_i . y)``.
    """
    rot = rotation(phi)
    drot = np.array([[-math.sin(phi), -math.cos(phi)], [math.cos(phi), -math.sin(phi)]])
    a = np.zeros((4, 7))
    da = np.zeros((4, 7))
    for i, (r, e) in enumerate(zip(wheel_positions(robot), ROLLER_AXES, strict=True)):
        a[i, 0:2] = rot @ e
        da[i, 0:2] = drot @ e
        a[i, 2] = e @ np.array([-r[1], r[0]])
        a[i, 3 + i] = -robot.wheel_radius * (e @ FORWARD)
    return a, da


def rigid_rhs(robot: RobotParams, torque: Torque) -> Callable[[float, NDArray], NDArray]:
    """``d/dt (X, Y, phi, Xd, Yd, phid, thetad_1..4)`` of the body on rollers that do not slip."""
    mass = np.diag([robot.mass, robot.mass, robot.yaw_inertia, *[robot.wheel_inertia] * 4])

    def rhs(t: float, y: NDArray) -> NDArray:
        nu = y[3:]
        a, da = constraint_matrix(robot, y[2])
        q = np.zeros(7)
        q[3:] = torque(t) - robot.friction * nu[3:]
        kkt = np.zeros((11, 11))
        kkt[:7, :7] = mass
        kkt[:7, 7:] = -a.T
        kkt[7:, :7] = a
        rhs_vec = np.concatenate([q, -(da * nu[2]) @ nu])
        nudot = np.linalg.solve(kkt, rhs_vec)[:7]
        return np.concatenate([nu[:3], nudot])

    return rhs


def contact_forces(
    robot: RobotParams, y: NDArray, mu: float, slip_scale: float, loads: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Slip velocities along the roller axes and the ground's forces along them at state ``y``."""
    rot = rotation(y[2])
    slip = np.zeros(4)
    for i, (r, e) in enumerate(zip(wheel_positions(robot), ROLLER_AXES, strict=True)):
        contact_velocity = y[3:5] + y[5] * (rot @ np.array([-r[1], r[0]]))
        rim_velocity = robot.wheel_radius * y[6 + i] * (rot @ FORWARD)
        slip[i] = (rot @ e) @ (contact_velocity - rim_velocity)
    return slip, -mu * loads * np.tanh(slip / slip_scale)


def slip_rhs(
    robot: RobotParams, torque: Torque, mu: float, slip_scale: float, loads: NDArray[np.float64]
) -> Callable[[float, NDArray], NDArray]:
    """``d/dt (X, Y, phi, Xd, Yd, phid, thetad_1..4)`` of the body and four wheels with slip."""

    def rhs(t: float, y: NDArray) -> NDArray:
        rot = rotation(y[2])
        _, force = contact_forces(robot, y, mu, slip_scale, loads)
        total = np.zeros(2)
        moment = 0.0
        wheel_acc = np.zeros(4)
        u = torque(t)
        for i, (r, e) in enumerate(zip(wheel_positions(robot), ROLLER_AXES, strict=True)):
            f = force[i] * (rot @ e)
            total += f
            moment += cross(rot @ r, f)
            # the ground's push along the rolling direction acts at the rim, R below the axle
            reaction = robot.wheel_radius * (f @ (rot @ FORWARD))
            wheel_acc[i] = (u[i] - robot.friction * y[6 + i] - reaction) / robot.wheel_inertia
        return np.concatenate([y[3:6], total / robot.mass, [moment / robot.yaw_inertia], wheel_acc])

    return rhs


def held(torques: NDArray[np.float64], period: float) -> Torque:
    """A torque held constant over each control period (``torques[k]`` on ``[k, k + 1) period``)."""

    def torque(t: float) -> NDArray[np.float64]:
        return torques[min(int(t / period), len(torques) - 1)]

    return torque


def integrate(
    rhs: Callable[[float, NDArray], NDArray],
    y0: NDArray,
    period: float,
    steps: int,
    method: str = "DOP853",
    rtol: float = 1e-11,
    atol: float = 1e-12,
) -> NDArray[np.float64]:
    """The state at every control instant ``k period``, ``k = 0..steps``, one solve per period.

    Each period is solved on its own, so the held torque never jumps inside a solve.
    """
    out = [np.asarray(y0, dtype=np.float64)]
    y = out[0]
    for k in range(steps):
        sol = solve_ivp(rhs, (k * period, (k + 1) * period), y, method=method, rtol=rtol, atol=atol)
        y = sol.y[:, -1]
        out.append(y)
    return np.array(out)


def kinetic_energy(robot: RobotParams, y: NDArray) -> float:
    """The kinetic energy of the body and the wheels at state ``y``, J."""
    return 0.5 * (
        robot.mass * (y[3] ** 2 + y[4] ** 2)
        + robot.yaw_inertia * y[5] ** 2
        + robot.wheel_inertia * float(np.sum(y[6:10] ** 2))
    )


def body_velocity(y: NDArray) -> NDArray[np.float64]:
    """The body-frame velocity ``(vx, vy, w)`` at state ``y``."""
    return np.concatenate([rotation(y[2]).T @ y[3:5], [y[5]]])


def state_from_body(pose: Sequence[float], v: Sequence[float], wheel_speeds: Sequence[float]) -> NDArray:
    """A reference state from a pose, a body-frame velocity and the wheel speeds."""
    world = rotation(pose[2]) @ np.asarray(v[:2], dtype=np.float64)
    return np.concatenate([np.asarray(pose, dtype=np.float64), world, [v[2]], wheel_speeds])
