"""Scenarios: everything a user varies about an experiment, as one object made from plain data.

A :class:`Scenario` bundles the reference trajectory, the disturbances, the plant uncertainty, the
sensor noise, the torque limit, the episode length and the initial pose. :meth:`Scenario.draw`
turns it into the concrete arrays of one episode, drawing every random part from one generator.

The named presets are :mod:`mecanum_gym.scenario.presets`'s;
:func:`~mecanum_gym.scenario.presets.make_scenario` builds a scenario from a preset name or plain data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.scenario.actuator import Actuator, make_actuator
from mecanum_gym.scenario.disturbances import Disturbance, encode_disturbances, make_disturbances
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.sensors import SensorNoise, Sensors, make_sensors
from mecanum_gym.scenario.traction import Traction, make_traction
from mecanum_gym.scenario.trajectories import Trajectory, evaluate_row, make_trajectory
from mecanum_gym.scenario.uncertainty import ParameterUncertainty, make_uncertainty
from mecanum_gym.specs import check_fields, check_real, check_value, to_spec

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


def _vector3(value: Any, where: str, *, nonnegative: bool = False) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != 3:
        raise ValueError(f"{where} must be three numbers (x, y, phi), got {value!r}")
    x, y, phi = (check_real(v, f"{where}[{i}]") for i, v in enumerate(value))
    if nonnegative and min(x, y, phi) < 0.0:
        raise ValueError(f"{where} must be >= 0, got {value!r}")
    return x, y, phi


@dataclass(frozen=True)
class Scenario:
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

    name: str = "custom"
    trajectory: Trajectory = field(default_factory=lambda: make_trajectory("circle"))
    disturbances: tuple[Disturbance, ...] = ()
    robot: RobotParams = field(default_factory=RobotParams)
    uncertainty: ParameterUncertainty = field(default_factory=ParameterUncertainty)
    sensor_noise: SensorNoise = field(default_factory=SensorNoise)
    actuator: Actuator = field(default_factory=Actuator)
    sensors: Sensors = field(default_factory=Sensors)
    torque_limit: float = 30.0
    duration: float = 30.0
    initial_offset: tuple[float, float, float] = (0.0, -1.0, 0.0)
    initial_offset_range: tuple[float, float, float] = (0.0, 0.0, 0.0)
    description: str = ""
    dynamics: str = "paper"
    traction: Traction | None = None

    def __post_init__(self) -> None:
        if self.dynamics not in RIGID_DYNAMICS:
            raise ValueError(f"dynamics must be one of {list(RIGID_DYNAMICS)}, got {self.dynamics!r}")
        object.__setattr__(self, "traction", make_traction(self.traction))
        object.__setattr__(self, "trajectory", make_trajectory(self.trajectory))
        object.__setattr__(self, "disturbances", make_disturbances(self.disturbances))
        object.__setattr__(self, "uncertainty", make_uncertainty(self.uncertainty))
        robot = self.robot
        if isinstance(robot, Mapping):
            robot = RobotParams().replace(**robot)
        if not isinstance(robot, RobotParams):
            raise ValueError(f"robot must be RobotParams or a mapping, got {robot!r}")
        object.__setattr__(self, "robot", robot)
        noise = self.sensor_noise
        if isinstance(noise, Mapping):
            noise = SensorNoise(**check_fields(SensorNoise, noise, "sensor_noise"))
        if not isinstance(noise, SensorNoise):
            raise ValueError(f"sensor_noise must be SensorNoise or a mapping, got {noise!r}")
        object.__setattr__(self, "sensor_noise", noise)
        object.__setattr__(self, "actuator", make_actuator(self.actuator))
        if self.traction is not None:
            self.traction.check(robot)
        if self.body_model == "newton_euler" and self.actuator.coulomb_friction != 0.0:
            raise ValueError(
                "actuator.coulomb_friction is modelled with the paper's dynamics and with traction, "
                "not with newton_euler"
            )
        object.__setattr__(self, "sensors", make_sensors(self.sensors))
        for name in ("torque_limit", "duration"):
            value = check_value(getattr(self, name), name, allow_range=False)
            if not (0.0 < value < math.inf):  # type: ignore[operator]
                raise ValueError(f"{name} must be a finite number > 0, got {getattr(self, name)!r}")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "initial_offset", _vector3(self.initial_offset, "initial_offset"))
        object.__setattr__(
            self,
            "initial_offset_range",
            _vector3(self.initial_offset_range, "initial_offset_range", nonnegative=True),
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
            pose = np.asarray(_vector3(options["initial_pose"], "options['initial_pose']"))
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
            "sensor_noise": {f.name: getattr(self.sensor_noise, f.name) for f in fields(SensorNoise)},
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
