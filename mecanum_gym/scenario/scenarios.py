"""Scenarios: everything a user varies about an experiment, as one object made from plain data.

A :class:`Scenario` bundles the reference trajectory, the disturbances, the plant uncertainty, the
sensor noise, the torque limit, the episode length and the initial pose. :meth:`Scenario.draw`
turns it into the concrete arrays of one episode, drawing every random part from one generator.

The named presets are :mod:`mecanum_gym.scenario.presets`'s;
:func:`~mecanum_gym.scenario.presets.make_scenario` builds a scenario from a preset name or plain data.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.scenario.actuator import Actuator, make_actuator
from mecanum_gym.scenario.disturbances import Disturbance, encode_disturbances, make_disturbances
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.sensors import SensorNoise, Sensors, make_sensor_noise, make_sensors
from mecanum_gym.scenario.traction import Traction, make_traction
from mecanum_gym.scenario.trajectories import Trajectory, evaluate_row, make_trajectory
from mecanum_gym.scenario.uncertainty import ParameterUncertainty, make_uncertainty
from mecanum_gym.specs import Check, Checked, check_fields, checked, one_of, real, text, to_spec, vector

__all__ = ["RIGID_DYNAMICS", "EpisodeDraw", "Scenario", "reset_options"]

#: The rigid body models a scenario's ``dynamics`` may name.
RIGID_DYNAMICS = ("paper", "newton_euler")


def reset_options(options: Any) -> dict[str, Any]:
    """``reset``'s ``options`` as a new dict (``None``: empty).

    :raises ValueError: ``options`` is neither ``None`` nor a mapping.
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ValueError(f"reset options must be a dict (or None), got {options!r}")
    return dict(options)


@dataclass(frozen=True)
class EpisodeDraw:
    """The concrete parameters of one episode, as drawn by :meth:`Scenario.draw`.

    :param robot: the true robot parameters.
    :param trajectory: the kernel row of the reference trajectory.
    :param disturbances: the kernel table of the disturbances.
    :param initial_pose: ``(x, y, phi)`` at ``t = 0`` (the robot starts at rest).
    :param noise_key: key of the counter-based generator of in-episode noise.
    :param actuator: the actuator of the episode (fixed values).
    :param sensors: the sensors of the episode (fixed values).
    :param traction: ``(mu, s_0, normal loads)`` of the contact, ``None`` for rollers that never
        slip.
    """

    robot: RobotParams
    trajectory: NDArray[np.float64]
    disturbances: NDArray[np.float64]
    initial_pose: NDArray[np.float64]
    noise_key: int
    actuator: Actuator = field(default_factory=Actuator)
    sensors: Sensors = field(default_factory=Sensors)
    traction: tuple[float, float, NDArray[np.float64]] | None = None


def _part(make: Callable[[Any], Any]) -> Check:
    """The check of a part of a scenario that ``make`` builds from plain data (or takes as it is)."""

    def check(value: Any, where: str) -> Any:
        return make(value)

    return check


def _robot(value: Any, where: str) -> RobotParams:
    """The nominal robot: an instance, or a mapping of parameters that replace the defaults."""
    if isinstance(value, Mapping):
        return RobotParams().replace(**value)
    if not isinstance(value, RobotParams):
        raise ValueError(f"{where} must be RobotParams or a mapping, got {value!r}")
    return value


#: A pose (x, y, phi) and its half-widths.
_POSE = vector(3, real())
_SPREAD = vector(3, real(at_least=0.0))


@dataclass(frozen=True)
class Scenario(Checked):
    """One experiment: reference, plant, disturbances, noise, limits and start.

    :param name: a label.
    :param trajectory: the reference trajectory.
    :param disturbances: disturbance torques (summed).
    :param robot: the nominal robot, the only one controllers know.
    :param uncertainty: factors from the nominal to the true robot.
    :param sensor_noise: measurement noise.
    :param actuator: delay, lag, torque-speed line and dry friction of the wheel drives
        (:class:`~mecanum_gym.scenario.actuator.Actuator`; default: ideal).
    :param sensors: latency and encoders (:class:`~mecanum_gym.scenario.sensors.Sensors`; default: exact,
        current measurements).
    :param torque_limit: actuator saturation per wheel, N m; the action 1.0 maps to it.
    :param duration: episode length, s (truncation).
    :param initial_offset: initial pose minus the reference pose at ``t = 0``.
    :param initial_offset_range: half-widths of a uniform random addition to ``initial_offset``.
    :param description: one line for tables and plots.
    :param dynamics: the rigid body model: ``"paper"`` (the paper's ``M qddot + D qdot = u -
        tau_d`` in the wheel speeds, the reproduction) or ``"newton_euler"`` (the rigid body on
        rollers that never slip, with the velocity-product terms; see
        :mod:`mecanum_gym.physics.robot`). Ignored when ``traction`` is set.
    :param traction: the floor's grip on the rollers (:class:`~mecanum_gym.scenario.traction.Traction` or a
        mapping of its fields); ``None``: rollers that never slip. With it the body is the slip
        model, whose limit of infinite grip is ``newton_euler``.
    """

    name: str = checked("custom", text())
    trajectory: Trajectory = checked(check=_part(make_trajectory), factory=lambda: make_trajectory("circle"))
    disturbances: tuple[Disturbance, ...] = checked((), _part(make_disturbances))
    robot: RobotParams = checked(check=_robot, factory=RobotParams)
    uncertainty: ParameterUncertainty = checked(check=_part(make_uncertainty), factory=ParameterUncertainty)
    sensor_noise: SensorNoise = checked(check=_part(make_sensor_noise), factory=SensorNoise)
    actuator: Actuator = checked(check=_part(make_actuator), factory=Actuator)
    sensors: Sensors = checked(check=_part(make_sensors), factory=Sensors)
    torque_limit: float = checked(30.0, real(above=0.0))
    duration: float = checked(30.0, real(above=0.0))
    initial_offset: tuple[float, float, float] = checked((0.0, -1.0, 0.0), _POSE)
    initial_offset_range: tuple[float, float, float] = checked((0.0, 0.0, 0.0), _SPREAD)
    description: str = checked("", text())
    dynamics: str = checked("paper", one_of(*RIGID_DYNAMICS))
    traction: Traction | None = checked(None, _part(make_traction))

    def __post_init__(self) -> None:
        super().__post_init__()
        for where, value in (
            ("actuator.delay", self.actuator.delay),
            ("sensors.latency", self.sensors.latency),
        ):
            if (value[1] if isinstance(value, tuple) else value) >= self.duration:
                raise ValueError(
                    f"{where} must be shorter than the episode ({self.duration} s), got {value!r}"
                )
        if self.traction is not None:
            self.traction.check(self.robot)
        if self.body_model == "newton_euler" and self.actuator.coulomb_friction != 0.0:
            raise ValueError(
                "actuator.coulomb_friction is modelled with the paper's dynamics and with traction, "
                "not with newton_euler"
            )

    @property
    def body_model(self) -> str:
        """The model integrated: ``"traction"`` when the scenario has one, else ``dynamics``."""
        return "traction" if self.traction is not None else self.dynamics

    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with some fields replaced; values may be plain data.

        :raises ValueError: unknown field.
        """
        return replace(self, **check_fields(Scenario, overrides, "scenario"))

    def draw(self, rng: np.random.Generator, options: Mapping[str, Any] | None = None) -> EpisodeDraw:
        """Draw one episode.

        The order of the draws is fixed: true robot, trajectory, disturbances, initial offset,
        noise key, actuator, sensors, traction (a fixed value draws nothing).

        :param rng: the env's ``np_random``.
        :param options: ``reset`` options: ``initial_pose`` (x, y, phi) replaces the drawn start;
            ``robot`` (a mapping of true parameter values) replaces the drawn true robot.
        :raises ValueError: an unknown option or an invalid value.
        """
        options = reset_options(options)
        unknown = set(options) - {"initial_pose", "robot"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; known: ['initial_pose', 'robot']")
        robot = self.uncertainty.sample(self.robot, rng)
        trajectory = self.trajectory.encode(rng)
        disturbances = encode_disturbances(self.disturbances, rng)
        offset = np.asarray(self.initial_offset) + rng.uniform(-1.0, 1.0, 3) * np.asarray(
            self.initial_offset_range
        )
        noise_key = int(rng.integers(0, 2**63 - 1))
        actuator = self.actuator.sample(rng)
        sensors = self.sensors.sample(rng)
        start, _, _ = evaluate_row(trajectory, [0.0])
        pose = start[0] + offset
        if options.get("initial_pose") is not None:
            pose = np.asarray(_POSE(options["initial_pose"], "options['initial_pose']"))
        if options.get("robot") is not None:
            if not isinstance(options["robot"], Mapping):
                raise ValueError("options['robot'] must be a mapping of parameter values")
            robot = robot.replace(**options["robot"])
        traction = None if self.traction is None else self.traction.draw(robot, rng)
        return EpisodeDraw(
            robot, trajectory, disturbances, pose.astype(np.float64), noise_key, actuator, sensors, traction
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (YAML/JSON); :func:`~mecanum_gym.scenario.presets.make_scenario` reads it back."""
        return {
            "name": self.name,
            "trajectory": to_spec(self.trajectory),
            "disturbances": [to_spec(d) for d in self.disturbances],
            "robot": self.robot.to_dict(),
            "uncertainty": self.uncertainty.to_dict(),
            "sensor_noise": self.sensor_noise.to_dict(),
            "actuator": self.actuator.to_dict(),
            "sensors": self.sensors.to_dict(),
            "torque_limit": self.torque_limit,
            "duration": self.duration,
            "initial_offset": list(self.initial_offset),
            "initial_offset_range": list(self.initial_offset_range),
            "description": self.description,
            "dynamics": self.dynamics,
            "traction": None if self.traction is None else self.traction.to_dict(),
        }
