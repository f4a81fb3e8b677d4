"""The Newton-Euler rigid body and the slip model against the independent reference models."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray
from reference_models import (
    GRAVITY,
    body_velocity,
    held,
    integrate,
    kinetic_energy,
    rigid_rhs,
    slip_rhs,
    state_from_body,
    static_normal_loads,
)
from scipy.integrate import solve_ivp

from mecanum_gym.envs.env import MecanumTrackEnv
from mecanum_gym.envs.simulator import BatchSimulator, SimulationConfig
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv
from mecanum_gym.physics import layout
from mecanum_gym.scenario.presets import make_scenario
from mecanum_gym.scenario.robot import RobotParams, inverse_kinematics_matrix
from mecanum_gym.scenario.robot import kinetic_energy as paper_kinetic_energy
from mecanum_gym.scenario.traction import Traction, normal_loads

LIMIT = 30.0
PERIOD = 0.01
DRIVE_AND_TURN = np.array([3.0, 0.0, 0.0, 3.0])  # 1.5 N m forward plus 1.5 N m turning on each wheel
W, POSE, V = layout.S_WHEEL_SPEED, layout.S_POSE, layout.S_BODY_VELOCITY


def run_open_loop(
    torques: NDArray[np.float64],
    pose0: tuple[float, float, float] = (0.0, 0.0, 0.0),
    robot: RobotParams | None = None,
    slip_substeps: int = SimulationConfig.slip_substeps,
    **scenario: object,
) -> tuple[NDArray[np.float64], BatchSimulator]:
    """States after each of the held ``torques`` (N m), from rest at ``pose0``."""
    sc = make_scenario(
        "nominal",
        torque_limit=LIMIT,
        duration=len(torques) * PERIOD,
        robot=robot or RobotParams(),
        **scenario,
    )
    sim = BatchSimulator(sc, SimulationConfig(control_period=PERIOD, slip_substeps=slip_substeps), 1)
    sim.load([0], [sc.draw(np.random.default_rng(0), {"initial_pose": pose0})])
    states = [sim.state[0].copy()]
    for u in torques:
        sim.step(u[None] / LIMIT)
        states.append(sim.state[0].copy())
    return np.array(states), sim


def random_torques(steps: int, scale: float, seed: int = 1) -> NDArray[np.float64]:
    return np.random.default_rng(seed).uniform(-scale, scale, (steps, 4))


def test_newton_euler_matches_the_model_with_the_no_slip_constraints_as_multipliers() -> None:
    robot = RobotParams()
    torques = random_torques(150, 8.0)
    states, _ = run_open_loop(torques, (0.2, -0.1, 0.3), dynamics="newton_euler")
    y0 = state_from_body((0.2, -0.1, 0.3), (0.0, 0.0, 0.0), np.zeros(4))
    ref = integrate(rigid_rhs(robot, held(torques, PERIOD)), y0, PERIOD, len(torques))
    np.testing.assert_allclose(states[:, POSE : POSE + 3], ref[:, :3], atol=1e-6, rtol=0)
    np.testing.assert_allclose(states[:, W : W + 4], ref[:, 6:], atol=1e-5, rtol=0)
    for state, y in zip(states, ref, strict=True):
        np.testing.assert_allclose(state[V : V + 3], body_velocity(y), atol=1e-6)


def test_drive_and_turn_the_paper_model_misses_the_rigid_body_by_centimetres() -> None:
    torques = np.tile(DRIVE_AND_TURN, (200, 1))
    paper, _ = run_open_loop(torques)
    rigid, _ = run_open_loop(torques, dynamics="newton_euler")
    ref = integrate(rigid_rhs(RobotParams(), held(torques, PERIOD)), np.zeros(10), 0.5, 4)
    np.testing.assert_allclose(rigid[-1, POSE : POSE + 3], ref[-1, :3], atol=1e-6)
    gap = np.hypot(*(paper[-1, POSE : POSE + 2] - rigid[-1, POSE : POSE + 2]))
    assert gap > 0.05
    assert paper[-1, layout.S_PHI] == pytest.approx(rigid[-1, layout.S_PHI], abs=1e-9)


def test_newton_euler_equals_paper_without_yaw_and_without_the_free_wheel_mode() -> None:
    # u = (a, b, a, b) has no yaw moment (J^T u)_w = 0 and no component along n = (1, 1, -1, -1)
    ab = random_torques(100, 10.0)[:, :2]
    torques = np.column_stack([ab[:, 0], ab[:, 1], ab[:, 0], ab[:, 1]])
    paper, _ = run_open_loop(torques)
    rigid, _ = run_open_loop(torques, dynamics="newton_euler")
    np.testing.assert_allclose(rigid[:, : POSE + 3], paper[:, : POSE + 3], atol=1e-10)
    np.testing.assert_allclose(rigid[:, V : V + 3], paper[:, V : V + 3], atol=1e-10)
    assert np.abs(rigid[:, layout.S_PHI]).max() < 1e-12


def test_the_paper_energy_on_rigid_wheel_speeds_is_the_body_energy() -> None:
    robot = RobotParams()
    states, _ = run_open_loop(random_torques(80, 10.0), dynamics="newton_euler")
    for s in states[1:]:
        body = state_from_body(s[POSE : POSE + 3], s[V : V + 3], s[W : W + 4])
        np.testing.assert_allclose(
            paper_kinetic_energy(robot, s[W : W + 4]), kinetic_energy(robot, body), rtol=1e-12
        )
        np.testing.assert_allclose(s[W : W + 4], inverse_kinematics_matrix(robot) @ s[V : V + 3], atol=1e-10)


def test_the_free_wheel_mode_spins_the_paper_wheels_and_nothing_on_rollers() -> None:
    torques = np.tile(np.array([1.0, 1.0, -1.0, -1.0]), (100, 1))
    paper, _ = run_open_loop(torques)
    rigid, _ = run_open_loop(torques, dynamics="newton_euler")
    robot = RobotParams()
    assert np.abs(paper[-1, POSE : POSE + 3]).max() < 1e-12
    # along n the paper's wheels are free: I_w qddot = u - D qdot
    free = (1.0 / robot.friction) * (1.0 - math.exp(-robot.friction / robot.wheel_inertia))
    np.testing.assert_allclose(paper[-1, W : W + 4], free * torques[0], rtol=1e-6)
    assert np.abs(rigid[-1, : layout.S_POSE + 3]).max() < 1e-12
    assert np.abs(rigid[-1, V : V + 3]).max() < 1e-12


def test_slip_model_converges_at_second_order_to_the_reference_body_and_wheels() -> None:
    robot = RobotParams()
    torques = random_torques(50, 12.0, seed=3)  # above the traction limit at times: slips and sticks
    traction = {"friction_coefficient": 0.6, "slip_velocity_scale": 0.02}
    rhs = slip_rhs(robot, held(torques, PERIOD), 0.6, 0.02, static_normal_loads(robot))
    y0 = state_from_body((0.0, 0.0, 0.2), (0.0, 0.0, 0.0), np.zeros(4))
    ref = integrate(rhs, y0, PERIOD, len(torques), method="Radau", rtol=1e-10, atol=1e-12)
    assert (
        np.abs(
            ref[:, 6:] - (inverse_kinematics_matrix(robot) @ np.array([body_velocity(y) for y in ref]).T).T
        ).max()
        > 0.1
    )
    position, speed = [], []
    for substeps in (4, 16, 64):
        states, _ = run_open_loop(torques, (0.0, 0.0, 0.2), slip_substeps=substeps, traction=traction)
        position.append(np.abs(states[:, POSE : POSE + 3] - ref[:, :3]).max())
        speed.append(np.abs(states[:, W : W + 4] - ref[:, 6:]).max())
    # second order: each fourfold of the steps divides the errors by about 16 (at least 12 here)
    assert position[0] > 12.0 * position[1] > 144.0 * position[2]
    assert speed[0] > 12.0 * speed[1] > 144.0 * speed[2]
    # at 4 steps a period, on this half second: below 0.05 mm and 0.1 rad/s
    assert position[0] < 5e-5 and speed[0] < 0.1


def test_slip_model_converges_to_newton_euler_as_the_grip_grows() -> None:
    torques = np.tile(DRIVE_AND_TURN, (200, 1))
    rigid, _ = run_open_loop(torques, dynamics="newton_euler")

    def gap(mu: float, substeps: int) -> float:
        slip, _ = run_open_loop(torques, slip_substeps=substeps, traction={"friction_coefficient": mu})
        return float(np.hypot(*(slip[:, POSE : POSE + 2] - rigid[:, POSE : POSE + 2]).T).max())

    # with fine steps the gap is the model's, and shrinks as the grip grows; at the default steps
    # the integrator's own error adds to it
    gaps = [gap(mu, 256) for mu in (1.0, 10.0, 100.0)]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[1] < 1e-3 and gap(10.0, SimulationConfig.slip_substeps) < 1e-3


def test_slip_model_converges_to_newton_euler_under_nnasmc_on_the_paper_episode() -> None:
    import baselines

    poses = {}
    for name, extra in (
        ("rigid", {"dynamics": "newton_euler"}),
        ("slip", {"traction": {"friction_coefficient": 10.0}}),
    ):
        env = MecanumTrackEnv(scenario="paper", **extra)
        policy = baselines.make("nnasmc", env)
        obs, info = env.reset(seed=0)
        trace, start, done = [info["pose"]], True, False
        while not done:
            action, _ = policy.predict(obs[None], episode_start=np.array([start]))
            start = False
            obs, _, terminated, truncated, info = env.step(action[0])
            trace.append(info["pose"])
            done = terminated or truncated
        poses[name] = np.array(trace)
    gap = np.hypot(*(poses["slip"][:, :2] - poses["rigid"][:, :2]).T)
    assert len(poses["slip"]) == 3001
    assert gap.max() < 1e-3


def test_reference_slip_model_balances_work_kinetic_energy_and_dissipation() -> None:
    robot = RobotParams()
    mu, s0, loads = 0.5, 0.02, static_normal_loads(robot)
    torque = held(random_torques(30, 15.0, seed=5), PERIOD)
    rhs = slip_rhs(robot, torque, mu, s0, loads)

    def augmented(t: float, y: NDArray) -> NDArray:
        from reference_models import contact_forces

        slip, force = contact_forces(robot, y[:10], mu, s0, loads)
        power_in = float(torque(t) @ y[6:10])
        viscous = robot.friction * float(y[6:10] @ y[6:10])
        return np.concatenate([rhs(t, y[:10]), [power_in, viscous, -float(force @ slip)]])

    sol = solve_ivp(
        augmented, (0.0, 0.3), np.zeros(13), method="Radau", rtol=1e-10, atol=1e-12, max_step=PERIOD
    )
    end = sol.y[:, -1]
    assert end[12] > 1.0  # it did slip
    assert end[10] == pytest.approx(kinetic_energy(robot, end[:10]) + end[11] + end[12], rel=1e-7)


def test_kernel_energy_while_sliding_work_equals_kinetic_energy_plus_dissipation() -> None:
    robot = RobotParams(friction=0.0)
    mu = 0.3
    torques = np.tile(np.full(4, 20.0), (100, 1))  # far above the traction limit: every wheel slides
    states, sim = run_open_loop(torques, robot=robot, traction={"friction_coefficient": mu})
    work = torques[0] @ states[-1, layout.S_WHEEL_ANGLE : layout.S_WHEEL_ANGLE + 4]
    body = state_from_body(states[-1, POSE : POSE + 3], states[-1, V : V + 3], states[-1, W : W + 4])
    # sliding at speed s the contact dissipates mu N |s| (tanh(s / s0) = 1 to 1e-9 beyond 0.5 m/s)
    loads = normal_loads(robot)
    slips = []
    for s in states:
        sim.state[0] = s
        slips.append(
            np.abs(
                (robot.wheel_radius / math.sqrt(2.0))
                * (inverse_kinematics_matrix(robot) @ s[V : V + 3] - s[W : W + 4])
            )
        )
    slips = np.array(slips)
    dissipated = np.sum(0.5 * (slips[1:] + slips[:-1]) @ (mu * loads)) * PERIOD
    assert slips[10:].min() > 0.5
    assert work == pytest.approx(kinetic_energy(robot, body) + dissipated, rel=2e-3)


def test_no_friction_the_wheels_spin_and_the_body_stays() -> None:
    robot = RobotParams()
    torques = random_torques(50, 5.0)
    errors = []
    for substeps in (4, 64):
        states, sim = run_open_loop(torques, slip_substeps=substeps, traction={"friction_coefficient": 0.0})
        assert np.abs(states[:, POSE : POSE + 3]).max() == 0.0
        assert np.abs(states[:, V : V + 3]).max() == 0.0
        assert np.abs(sim.info(0)["traction_force"]).max() == 0.0
        # each wheel alone, I_w qddot = u - D qdot, exactly over each held step
        decay = math.exp(-robot.friction * PERIOD / robot.wheel_inertia)
        speed, error = np.zeros(4), 0.0
        for k, u in enumerate(torques):
            speed = u / robot.friction + (speed - u / robot.friction) * decay
            error = max(error, np.abs(states[k + 1, W : W + 4] - speed).max())
        errors.append(error)
    # the explicit midpoint rule on the lone wheel, second order: at 4 steps a period (h D / I_w =
    # 0.034) its error stays below 0.01 % of the 12.5 rad/s the torques drive, and 16 times the
    # steps cut it a hundredfold
    assert errors[0] < 1.25e-3 and errors[1] < errors[0] / 100.0


def coasting(substeps: int, coulomb: float, steps: int, v: tuple[float, float, float]) -> NDArray[np.float64]:
    """States of a robot at body velocity ``v`` at t = 0, wheels rolling, then left to coast."""
    robot = RobotParams()
    sc = make_scenario(
        "nominal",
        duration=steps * PERIOD,
        traction={"friction_coefficient": 0.6},
        actuator={"coulomb_friction": coulomb},
    )
    sim = BatchSimulator(sc, SimulationConfig(control_period=PERIOD, slip_substeps=substeps), 1)
    sim.load([0], [sc.draw(np.random.default_rng(0))])
    sim.state[0, V : V + 3] = v
    sim.state[0, W : W + 4] = inverse_kinematics_matrix(robot) @ np.array(v)
    states = [sim.state[0].copy()]
    for _ in range(steps):
        sim.step(np.zeros((1, 4)))
        states.append(sim.state[0].copy())
    return np.array(states)


@pytest.mark.parametrize("substeps", [1, 4])
@pytest.mark.parametrize("coulomb", [0.0, 1.5, 3.0])
@pytest.mark.parametrize("v", [(0.3, 0.5, 0.8), (0.0, 0.5, 0.0), (0.4, 0.0, 0.0), (0.0, 0.0, 0.8)])
def test_coasting_on_rollers_never_gains_energy_and_dry_friction_stops_the_wheels(
    substeps: int, coulomb: float, v: tuple[float, float, float]
) -> None:
    robot = RobotParams()
    states = coasting(substeps, coulomb, 300, v)
    bodies = [state_from_body(s[POSE : POSE + 3], s[V : V + 3], s[W : W + 4]) for s in states]
    energy = np.array([kinetic_energy(robot, body) for body in bodies])
    # every part of the step dissipates: the contact, the stop step, the rotation kept exact
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 0.01 * energy[0]
    if coulomb == 0.0 or v[0] * v[1] * v[2] != 0.0:
        return  # (translating and turning, a wheel's speed J v may change sign as the body slows)
    # along a symmetric motion every wheel turns as fast: dry friction stops them all and the
    # body, and none turns back by more than 0.01 rad/s
    wheels = states[:, W : W + 4]
    assert np.all(wheels[-1] == 0.0)
    assert np.abs(states[-1, V : V + 3]).max() < 1e-3
    assert np.all(wheels * np.sign(wheels[0]) > -0.01)


def test_dry_friction_on_rollers_takes_its_momentum_from_the_wheels_alone() -> None:
    # mu = 0: the body is free of the wheels; a wheel spinning at w0 loses F_c / I_w per second
    robot = RobotParams(friction=0.0)
    sc = make_scenario(
        "nominal", robot=robot, traction={"friction_coefficient": 0.0}, actuator={"coulomb_friction": 0.5}
    )
    sim = BatchSimulator(sc, SimulationConfig(control_period=PERIOD), 1)
    sim.load([0], [sc.draw(np.random.default_rng(0))])
    start = np.array([3.0, -2.0, 1.0, 0.0])
    sim.state[0, W : W + 4] = start
    sim.state[0, V : V + 3] = 0.0
    rate = 0.5 / robot.wheel_inertia
    for k in range(1, 30):
        sim.step(np.zeros((1, 4)))
        expected = np.sign(start) * np.maximum(np.abs(start) - rate * k * PERIOD, 0.0)
        np.testing.assert_allclose(sim.state[0, W : W + 4], expected, atol=1e-12)
    assert np.all(sim.state[0, V : V + 3] == 0.0)


def straight_push_limit(robot: RobotParams, mu: float) -> float:
    """The wheel torque at which a straight push needs mu N along each roller axis (rigid rollers)."""
    r = robot.wheel_radius
    # forward acceleration of the rigid body a = (4 u / R) / (m + 4 I_w / R^2), wheel qddot = a / R;
    # each roller carries f = (sqrt2 / R) (u - I_w qddot) (no viscous friction at rest)
    per_torque = (math.sqrt(2.0) / r) * (
        1.0 - robot.wheel_inertia * (4.0 / r) / (robot.mass + 4.0 * robot.wheel_inertia / r**2) / r
    )
    return mu * robot.mass * GRAVITY / 4.0 / per_torque


@pytest.mark.parametrize("fraction", [0.7, 1.3])
def test_a_straight_push_slides_only_above_the_traction_limit(fraction: float) -> None:
    robot = RobotParams(friction=0.0)
    mu = 0.5
    torque = fraction * straight_push_limit(robot, mu)
    states, sim = run_open_loop(
        np.tile(np.full(4, torque), (100, 1)), robot=robot, traction={"friction_coefficient": mu}
    )
    info = sim.info(0)
    slip = np.abs(info["wheel_slip"])
    force = np.abs(info["traction_force"])
    limit = mu * normal_loads(robot)
    scale = Traction().slip_velocity_scale
    if fraction < 1.0:
        assert slip.max() < 2.0 * scale
        np.testing.assert_allclose(force, fraction * limit, rtol=1e-3)
    else:
        assert slip.min() > 10.0 * scale
        np.testing.assert_allclose(force, limit, rtol=1e-6)
        acceleration = (states[-1, V + 1] - states[-50, V + 1]) / (49 * PERIOD)
        assert acceleration == pytest.approx(mu * GRAVITY / math.sqrt(2.0), rel=1e-5)


@pytest.mark.parametrize(
    "extra", [{}, {"dynamics": "newton_euler"}, {"traction": {"friction_coefficient": 0.4}}]
)
def test_a_mirrored_command_gives_the_mirrored_motion(extra: dict[str, object]) -> None:
    torques = random_torques(80, 12.0, seed=7)
    states, _ = run_open_loop(torques, **extra)
    # mirroring x -> -x swaps wheels 1 <-> 2 and 3 <-> 4 (and their roller axes)
    mirrored, _ = run_open_loop(torques[:, [1, 0, 3, 2]], **extra)
    flip = np.array([-1.0, 1.0, -1.0])
    np.testing.assert_allclose(mirrored[:, POSE : POSE + 3], states[:, POSE : POSE + 3] * flip, atol=1e-9)
    np.testing.assert_allclose(mirrored[:, V : V + 3], states[:, V : V + 3] * flip, atol=1e-9)
    np.testing.assert_allclose(mirrored[:, W : W + 4], states[:, W : W + 4][:, [1, 0, 3, 2]], atol=1e-9)


def test_the_slip_model_is_deterministic_and_the_vector_env_equals_single_envs() -> None:
    kwargs = {"scenario": "slippery"}
    vec = MecanumTrackVectorEnv(num_envs=3, **kwargs)
    obs, _ = vec.reset(seed=4)
    singles = [MecanumTrackEnv(**kwargs) for _ in range(3)]
    single_obs = [env.reset(seed=4 + i)[0] for i, env in enumerate(singles)]
    np.testing.assert_array_equal(obs, np.array(single_obs))
    rng = np.random.default_rng(0)
    for _ in range(30):
        action = rng.uniform(-1, 1, (3, 4)).astype(np.float32)
        obs, _, _, _, infos = vec.step(action)
        for i, env in enumerate(singles):
            o, _, _, _, info = env.step(action[i])
            np.testing.assert_array_equal(obs[i], o)
            np.testing.assert_array_equal(infos["wheel_slip"][i], info["wheel_slip"])
            np.testing.assert_array_equal(infos["traction_force"][i], info["traction_force"])


@pytest.mark.parametrize(
    ("traction", "field"),
    [
        ({"friction_coefficient": -0.1}, "traction.friction_coefficient"),
        ({"friction_coefficient": float("nan")}, "traction.friction_coefficient"),
        ({"friction_coefficient": [0.3, float("inf")]}, "traction.friction_coefficient"),
        ({"slip_velocity_scale": 0.0}, "traction.slip_velocity_scale"),
        ({"slip_velocity_scale": -1.0}, "traction.slip_velocity_scale"),
        ({"com_offset": [0.5, 0.4]}, "traction.com_offset"),
        ({"com_offset": [0.0]}, "traction.com_offset"),
        ({"grip": 1.0}, "traction"),
    ],
)
def test_bad_traction_is_refused_naming_the_field(traction: dict[str, object], field: str) -> None:
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        make_scenario("paper", traction=traction)


def test_bad_dynamics_is_refused() -> None:
    with pytest.raises(ValueError, match="dynamics"):
        make_scenario("paper", dynamics="lagrange")
    with pytest.raises(ValueError, match="coulomb_friction"):
        make_scenario("paper", dynamics="newton_euler", actuator={"coulomb_friction": 1.0})
    make_scenario("paper", traction={}, actuator={"coulomb_friction": 1.0})  # the slip model has it


def test_normal_loads_are_the_static_shares_of_the_weight() -> None:
    robot = RobotParams()
    loads = normal_loads(robot, (0.05, -0.1))
    np.testing.assert_allclose(loads, static_normal_loads(robot, (0.05, -0.1)), rtol=1e-12)
    assert loads.sum() == pytest.approx(robot.mass * GRAVITY)


def test_the_contact_solve_finds_the_one_solution_from_any_first_guess() -> None:
    from mecanum_gym.physics.traction import (
        CONTACT_FORCE,
        CONTACT_SLIP,
        CONTACT_TARGET,
        CONTACT_TOLERANCE,
        STEP_SCRATCH,
        solve_contact,
    )

    sc = make_scenario("slippery", traction={"friction_coefficient": 0.4})
    sim = BatchSimulator(sc, SimulationConfig(), 1)
    sim.load([0], [sc.draw(np.random.default_rng(0))])
    plant = sim.batch.plant[0]
    gain = plant[layout.P_CONTACT_GAIN : layout.P_CONTACT_GAIN + 16].reshape(4, 4)
    loads = plant[layout.P_LOADS : layout.P_LOADS + 4]
    rng = np.random.default_rng(2)
    for h in (1e-4, 0.01, 1.0):  # from a fine step to far beyond the contact's time constant
        for _ in range(20):
            c = rng.uniform(-3.0, 3.0, 4)
            answers = []
            for guess in (np.zeros(4), c.copy(), rng.uniform(-20.0, 20.0, 4)):
                work = np.zeros(STEP_SCRATCH)
                work[CONTACT_TARGET : CONTACT_TARGET + 4] = c
                work[CONTACT_SLIP : CONTACT_SLIP + 4] = guess
                work[CONTACT_FORCE : CONTACT_FORCE + 4] = -0.4 * loads * np.tanh(guess / 0.02)
                solve_contact(h, plant, work)
                s, f = work[CONTACT_SLIP : CONTACT_SLIP + 4], work[CONTACT_FORCE : CONTACT_FORCE + 4]
                force = -0.4 * loads * np.tanh(s / 0.02)
                np.testing.assert_allclose(f, force, rtol=1e-12, atol=1e-12)
                assert np.abs(s - c - h * gain @ force).max() <= CONTACT_TOLERANCE
                answers.append(s)
            np.testing.assert_allclose(answers[1], answers[0], atol=1e-9)
            np.testing.assert_allclose(answers[2], answers[0], atol=1e-9)


def test_a_step_beyond_the_free_wheels_stability_is_refused() -> None:
    # a 1 ms lag decays at 1000 1/s: the explicit midpoint rule, like explicit Euler, needs steps
    # below 2 ms
    sc = make_scenario("slippery", actuator={"time_constant": 0.001})
    with pytest.raises(ValueError, match="slip_substeps"):
        BatchSimulator(sc, SimulationConfig(slip_substeps=4), 1)  # 2.5 ms
    BatchSimulator(sc, SimulationConfig(slip_substeps=16), 1)  # 0.625 ms
