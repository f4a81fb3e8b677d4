"""Kinematics and the inertia matrix against the kinetic energy of eq. (7)."""

import numpy as np
import pytest

from mecanum_gym.scenario.plant import least_inertia
from mecanum_gym.scenario.robot import (
    RobotParams,
    body_to_world,
    forward_kinematics_matrix,
    inertia_matrix,
    inverse_kinematics_matrix,
    kinetic_energy,
)

ROBOTS = [RobotParams(), RobotParams(mass=150.0, yaw_inertia=9.0, wheel_radius=0.1, half_width=0.3)]


@pytest.mark.parametrize("robot", ROBOTS)
def test_forward_kinematics_inverts_inverse_kinematics(robot: RobotParams) -> None:
    f, j = forward_kinematics_matrix(robot), inverse_kinematics_matrix(robot)
    np.testing.assert_allclose(f @ j, np.eye(3), atol=1e-14)


def test_all_wheels_forward_drives_along_body_y() -> None:
    v = forward_kinematics_matrix(RobotParams()) @ np.ones(4)
    assert v[1] > 0.0
    np.testing.assert_allclose(v[[0, 2]], 0.0, atol=1e-15)
    np.testing.assert_allclose(v[1], RobotParams().wheel_radius)


@pytest.mark.parametrize("robot", ROBOTS)
def test_inertia_matrix_gives_the_kinetic_energy_of_eq7(robot: RobotParams) -> None:
    qdot = np.random.default_rng(0).normal(size=(200, 4)) * 10.0
    m = inertia_matrix(robot)
    quadratic = 0.5 * np.einsum("bi,ij,bj->b", qdot, m, qdot)
    np.testing.assert_allclose(quadratic, kinetic_energy(robot, qdot), rtol=1e-12)


@pytest.mark.parametrize("robot", ROBOTS)
def test_inertia_matrix_is_symmetric_positive_definite(robot: RobotParams) -> None:
    m = inertia_matrix(robot)
    np.testing.assert_allclose(m, m.T, atol=0.0)
    assert np.linalg.eigvalsh(m).min() > 0.0
    # The wheel-only mode (in the null space of F) has only the wheels' inertia.
    null = np.array([1.0, 1.0, -1.0, -1.0]) / 2.0
    np.testing.assert_allclose(forward_kinematics_matrix(robot) @ null, 0.0, atol=1e-15)
    np.testing.assert_allclose(null @ m @ null, robot.wheel_inertia, rtol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_least_inertia_is_the_least_eigenvalue_of_the_inertia_matrix(seed: int) -> None:
    rng = np.random.default_rng(seed)
    robot = RobotParams(*(rng.uniform(0.05, 3.0, 7) * [98.0, 4.1, 0.029, 0.4, 0.09, 0.52, 0.36]))
    eigenvalues = np.linalg.eigvalsh(inertia_matrix(robot))
    assert least_inertia(robot) == pytest.approx(eigenvalues[0], rel=1e-13)
    assert eigenvalues[1] > robot.wheel_inertia * (1.0 + 1e-9)  # the only mode with I_w alone


def test_closed_form_of_notes_and_the_papers_printed_numbering() -> None:
    robot = RobotParams()
    r, k = robot.wheel_radius, robot.lever
    a = robot.mass * r**2 / 8
    b = robot.yaw_inertia * r**2 / (16 * k**2)
    c, d = a + b + robot.wheel_inertia, a - b
    derived = np.array([[c, -b, d, b], [-b, c, b, d], [d, b, c, -b], [b, d, -b, c]])
    np.testing.assert_allclose(inertia_matrix(robot), derived, rtol=1e-12)
    printed = np.array([[c, -b, b, d], [-b, c, d, b], [b, d, c, -b], [d, b, -b, c]])
    swap = [0, 1, 3, 2]
    np.testing.assert_allclose(printed[np.ix_(swap, swap)], derived, rtol=1e-12)
    qdot = np.array([1.0, 0.0, 1.0, 0.0])
    assert not np.isclose(0.5 * qdot @ printed @ qdot, kinetic_energy(robot, qdot))


def test_body_to_world_rotates_planar_velocity_only() -> None:
    rot = body_to_world(np.pi / 2)
    np.testing.assert_allclose(rot @ np.array([1.0, 0.0, 0.3]), [0.0, 1.0, 0.3], atol=1e-15)
    phis = np.linspace(-3, 3, 7)
    rots = body_to_world(phis)
    np.testing.assert_allclose(
        np.einsum("bij,bkj->bik", rots, rots), np.broadcast_to(np.eye(3), (7, 3, 3)), atol=1e-15
    )


@pytest.mark.parametrize(
    ("field", "value"),
    [("mass", -1.0), ("mass", 0.0), ("yaw_inertia", 0.0), ("wheel_inertia", -0.1), ("friction", -0.4),
     ("wheel_radius", float("nan")), ("half_length", float("inf")), ("mass", "heavy")],
)  # fmt: skip
def test_non_physical_parameters_are_rejected_by_name(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        RobotParams(**{field: value})


def test_replace_rejects_unknown_fields() -> None:
    with pytest.raises(ValueError, match="unknown robot parameter"):
        RobotParams().replace(weight=3.0)
