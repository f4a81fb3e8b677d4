"""The MPC's plan against a direct solve of the same problem, its failure handling and its options.

The test builds the MPC's problem on its own: the nominal wheel model discretised by scipy's
matrix exponential, the prediction stepped in a plain loop, the cost of ``baselines.mpc_problem``'s
docstring assembled as a weighted least-squares problem, the terminal weight from scipy's Riccati
solver. Without an active bound the plan must be the normal equations' solution; with the torque
limit active, bounded least squares (scipy's BVLS) and the KKT conditions of the test's own
gradient.
"""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg
from scipy.optimize import lsq_linear

import baselines
import mecanum_gym  # noqa: F401  (registers the env)
from agents.residual import ResidualComposition, ResidualSpec, make_base_policy
from baselines.outer_loop import KinematicOuterLoop
from mecanum_gym.envs.observation import decode
from mecanum_gym.evaluation.episodes import evaluate
from mecanum_gym.physics.layout import WHEEL_SPEED_SCALE
from mecanum_gym.scenario.robot import RobotParams, body_to_world, inertia_matrix, inverse_kinematics_matrix

ROBOT = RobotParams()
DT, LIMIT, N = 0.01, 30.0, 6


def discretised(tau: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Ad, Bd)`` of ``(q, qdot, u)`` with inputs ``(u_c, w)`` over a period (zero-order hold)."""
    m = inertia_matrix(ROBOT)
    minv, eye, zero = np.linalg.inv(m), np.eye(4), np.zeros((4, 4))
    d = ROBOT.friction
    if tau > 0.0:
        a = np.block([[zero, eye, zero], [zero, -d * minv, minv], [zero, zero, -eye / tau]])
        b = np.block([[zero, zero], [zero, minv], [eye / tau, zero]])
    else:
        a = np.block([[zero, eye, zero], [zero, -d * minv, zero], [zero, zero, zero]])
        b = np.block([[zero, zero], [minv, minv], [zero, zero]])
    big = np.zeros((20, 20))
    big[:12, :12], big[:12, 12:] = a, b
    phi = scipy.linalg.expm(big * DT)
    ad, bd = phi[:12, :12], phi[:12, 12:]
    if tau == 0.0:  # the third block is the last command
        ad[8:12], bd[8:12] = 0.0, np.hstack((eye, zero))
    return ad, bd


def least_squares(
    state: np.ndarray,
    r0: np.ndarray,
    acc: np.ndarray,
    w: np.ndarray,
    tau: float,
    weights: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b)`` with the MPC's cost ``||A U - b||^2`` (plus a constant), ``U`` the stacked plan."""
    ad, bd = discretised(tau)
    m = inertia_matrix(ROBOT)
    minv = np.linalg.inv(m)
    # The MPC state (e, qdot, u): e' = e + int r dt - dq, (dq, qdot', u') from (ad, bd), q from 0.
    sa = np.zeros((12, 12))
    sa[0:4, 0:4] = np.eye(4)
    sa[0:4, 4:12] = -ad[0:4, 4:12]
    sa[4:12, 4:12] = ad[4:12, 4:12]
    sb = np.vstack((-bd[0:4, 0:4], bd[4:12, 0:4]))
    sw = np.vstack((-bd[0:4, 4:8], bd[4:12, 4:8]))
    stage = np.diag([weights[0]] * 4 + [weights[1]] * 4 + [0.0] * 4)
    effort = minv.T @ minv
    terminal = scipy.linalg.solve_discrete_are(sa, sb, stage, effort)
    steady = np.array([m @ acc + ROBOT.friction * (r0 + (i + 0.5) * DT * acc) - w[i] for i in range(N)])

    def deviations(plan: np.ndarray) -> np.ndarray:
        s, out = state.copy(), []
        for i in range(N):
            s = sa @ s + sb @ plan[i] + sw @ w[i]
            s[0:4] += DT * r0 + DT * DT * (i + 0.5) * acc
            out.append(np.concatenate((s[0:4], s[4:8] - r0 - (i + 1) * DT * acc, s[8:12] - steady[i])))
        return np.array(out)

    free = deviations(np.zeros((N, 4)))
    columns = [(deviations(unit.reshape(N, 4)) - free).ravel() for unit in np.eye(4 * N)]
    gamma = np.stack(columns, axis=1)
    roots = []
    for i in range(N):
        weight = terminal if i == N - 1 else stage
        values, vectors = np.linalg.eigh(weight)
        roots.append(vectors @ np.diag(np.sqrt(np.clip(values, 0.0, None))) @ vectors.T)
    root_q = scipy.linalg.block_diag(*roots)
    root_r = np.kron(np.eye(N), minv)  # ||M^-1 x||^2 = x^T R x
    a = np.vstack((root_q @ gamma, root_r))
    b = np.concatenate((-root_q @ free.ravel(), root_r @ steady.ravel()))
    return a, b


def mpc(tau: float = 0.0, coulomb: float = 0.0) -> baselines.MPCPolicy:
    env = gym.make("MecanumTrack-v0", scenario="paper")
    policy = baselines.make("mpc", env, horizon=N, model_time_constant=tau, model_coulomb_friction=coulomb)
    assert isinstance(policy, baselines.MPCPolicy)
    return policy


@pytest.mark.parametrize(("tau", "coulomb"), [(0.0, 0.0), (0.03, 1.5)])
def test_the_first_move_is_the_direct_solution_without_active_bounds(tau: float, coulomb: float) -> None:
    policy = mpc(tau, coulomb)
    obs = np.zeros(15, dtype=np.float32)
    obs[0:3] = [0.004, -0.003, 0.002]
    obs[3:5] = [np.cos(0.3), np.sin(0.3)]
    obs[5:11] = [0.3, -0.2, 0.1, 0.05, 0.02, -0.01]
    # Wheels turning about as the reference asks, 0.3 rad/s off: torques well inside the limit.
    along = inverse_kinematics_matrix(ROBOT) @ body_to_world(0.3).T @ obs[5:8].astype(np.float64)
    obs[11:15] = (along + np.array([0.3, -0.2, 0.1, -0.3])) * WHEEL_SPEED_SCALE
    decoded = decode(obs)
    outer = KinematicOuterLoop(ROBOT, DT, policy.options, type(policy.memory)())
    outer.memory.allocate(1)
    r0, acc = (x[0] for x in outer.references(decoded))
    action, _ = policy.predict(obs, episode_start=True)
    # The first step: no angle error, the Kalman filter at the measured speeds without disturbance.
    state = np.concatenate((np.zeros(4), decoded.wheel_speeds[0], np.zeros(4)))
    w = np.array([-coulomb * np.sign(r0 + (i + 0.5) * DT * acc) for i in range(N)])
    a, b = least_squares(state, r0, acc, w, tau, (12.0**4, 2 * 12.0**2))
    direct = np.linalg.lstsq(a, b, rcond=None)[0].reshape(N, 4)
    assert np.abs(direct).max() < LIMIT
    np.testing.assert_allclose(policy.plan[0], direct, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(action, np.float32(direct[0] / LIMIT), rtol=1e-5, atol=1e-6)
    assert policy.solver_failures == 0 and policy.solves == 0  # inside the bounds: no OSQP solve
    # OSQP on the same problem finds the same plan.
    linear = -policy.problem.hessian @ policy.plan[0].ravel()
    solver = policy._solver()
    solver.update(q=linear)
    np.testing.assert_allclose(solver.solve(raise_error=False).x, direct.ravel(), rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("tau", [0.0, 0.02])
def test_with_the_torque_limit_active_the_plan_solves_the_bounded_problem(tau: float) -> None:
    policy = mpc(tau, 0.5)
    policy.memory.allocate(1)
    rng = np.random.default_rng(7)
    state = np.concatenate((rng.normal(0.0, 0.02, 4), rng.normal(0.0, 3.0, 4), rng.normal(0.0, 5.0, 4)))
    r0, acc = rng.normal(0.0, 3.0, 4) + np.array([25.0, -20.0, 0.0, 0.0]), rng.normal(0.0, 2.0, 4)
    torques = np.repeat(rng.normal(0.0, 1.0, 4)[None], N, axis=0)
    policy._solve(
        policy.problem.linear_term(
            state[None], speed_reference=r0[None], acceleration_reference=acc[None], torques=torques[None]
        )
    )
    plan = policy.plan[0].ravel()
    a, b = least_squares(state, r0, acc, torques, tau, (12.0**4, 2 * 12.0**2))
    bounded = lsq_linear(a, b, bounds=(-LIMIT, LIMIT), method="bvls", tol=1e-14).x
    active = np.isclose(np.abs(bounded), LIMIT)
    assert active.sum() >= 4 and not active.all(), "the case must have active and free commands"
    np.testing.assert_allclose(plan, bounded, rtol=0, atol=1e-5)
    # KKT of the test's own problem: zero gradient on free commands, pointing outwards at a bound.
    gradient = 2.0 * a.T @ (a @ plan - b)
    scale = np.abs(2.0 * a.T @ b).max()
    at_upper, at_lower = plan >= LIMIT - 1e-9, plan <= -LIMIT + 1e-9
    free = ~(at_upper | at_lower)
    assert np.all(np.abs(gradient[free]) <= 1e-6 * scale)
    assert np.all(gradient[at_upper] <= 1e-6 * scale) and np.all(gradient[at_lower] >= -1e-6 * scale)


class FailingSolver:
    """An OSQP stand-in whose solve fails, by a status or by raising."""

    def __init__(self, raises: bool) -> None:
        self.raises = raises

    def update(self, **_: object) -> None:
        pass

    def warm_start(self, **_: object) -> None:
        pass

    def solve(self, raise_error: bool = False) -> SimpleNamespace:
        if self.raises:
            raise ValueError("solver failed")
        return SimpleNamespace(info=SimpleNamespace(status_val=7), x=np.full(4 * N, np.nan), y=None)


def test_a_failed_solve_keeps_the_shifted_plan_and_is_counted() -> None:
    env = gym.make("MecanumTrack-v0", scenario="paper")
    policy = baselines.make("mpc", env, horizon=N)
    assert isinstance(policy, baselines.MPCPolicy)
    obs, _ = env.reset(seed=0)
    policy.predict(obs, episode_start=True)
    plan = policy.plan[0]
    for failures, raises in ((1, False), (2, True)):
        policy._solvers[0] = FailingSolver(raises)
        action, _ = policy.predict(obs)
        expected = np.concatenate((plan[failures:], np.repeat(plan[-1:], failures, axis=0)))
        np.testing.assert_array_equal(policy.plan[0], np.clip(expected, -LIMIT, LIMIT))
        assert np.array_equal(action, np.clip(expected[0] / LIMIT, -1.0, 1.0).astype(np.float32))
        assert policy.solver_failures == failures
    policy.predict(obs, episode_start=True)  # a new episode sets the solver up again
    assert policy.solver_failures == 2 and not isinstance(policy._solvers[0], FailingSolver)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"horizon": 0}, r"'horizon' must be a whole number >= 1"),
        ({"horizon": 2.5}, r"'horizon' must be a whole number"),
        ({"angle_weight": 0.0}, r"'angle_weight' must be > 0"),
        ({"speed_weight": -1.0}, r"'speed_weight' must be >= 0"),
        ({"disturbance_noise": 0.0}, r"'disturbance_noise' must be > 0"),
        ({"speed_noise": float("nan")}, r"'speed_noise' must be finite"),
        ({"model_delay": 0.005}, r"'model_delay' must be a whole number of control periods"),
    ],
)
def test_bad_mpc_options_are_refused_by_name(options: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        baselines.make("mpc", gym.make("MecanumTrack-v0"), **options)


def test_the_mpc_is_a_residual_base() -> None:
    env = gym.make("MecanumTrack-v0", scenario="paper")
    spec = ResidualSpec(base="mpc")
    composition = ResidualComposition(make_base_policy(spec, env), spec)
    alone = baselines.make("mpc", env)
    obs, _ = env.reset(seed=0)
    for step in range(20):
        composition.observe(obs[None], np.array([step == 0]))
        applied = composition.compose(np.zeros((1, 4)))
        expected, _ = alone.predict(obs, episode_start=step == 0)
        np.testing.assert_array_equal(applied[0], expected.astype(np.float64))
        obs, *_ = env.step(applied[0])


@pytest.mark.slow
def test_the_default_mpc_settles_at_least_as_close_as_the_default_smc_on_paper() -> None:
    def settled(name: str) -> float:
        result = evaluate(lambda env: baselines.make(name, env), "paper", [0])
        return result.summary["settled_rmse"]["mean"]

    assert settled("mpc") <= settled("smc")
