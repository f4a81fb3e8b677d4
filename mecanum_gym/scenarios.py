"""Scenarios: everything a user varies about an experiment, as one object made from plain data.

A :class:`Scenario` bundles the reference trajectory, the disturbances, the plant uncertainty, the
sensor noise, the torque limit, the episode length and the initial pose. :meth:`Scenario.draw`
turns it into the concrete arrays of one episode, drawing every random part from one generator.

Named presets (:data:`PRESETS`):

========================  =================================================================================
name                      what it is
========================  =================================================================================
``paper``                 the paper's section 4: circle ``r = 2 m``, ``w = 0.25 rad/s``, start 1 m inside
                          it at ``(0, 1, 0)``, ``delta(t) = 2 sin(t)`` N m on every wheel for
                          ``10 <= t <= 16`` s, exact model, 30 s, torque limit 30 N m.
``nominal``               the paper's robot and circle with no disturbance, no uncertainty, no noise and
                          a torque limit (1000 N m) that the paper's gains never reach.
``randomized``            for robustness studies: a random smooth curve, true mass, inertias, friction and
                          wheel radius drawn around the nominal ones, a random windowed sine and white
                          noise on the wheels, sensor noise and a random initial offset.
``heavy_payload``         ``paper`` with a true mass and yaw inertia drawn in 1.3 to 1.7 times what the
                          model knows.
``high_friction``         ``paper`` with a wheel friction drawn in 3 to 7 times the nominal one.
``figure_eight``          a figure-eight path, ``paper``'s disturbance with an amplitude drawn in 1 to
                          3 N m.
``square``                a square path with sharp corners, the same disturbance as ``figure_eight``.
``slippery``              ``paper`` on traction-limited rollers (:mod:`mecanum_gym.traction`), friction
                          coefficient drawn in 0.3 to 0.5 per episode (wet or dusty concrete).
``randomized_s2r``        ``randomized`` with the real-robot effects of :mod:`mecanum_gym.plant` drawn per
                          episode: actuation delay 0-2 control periods (0-20 ms), motor lag 10-50 ms,
                          Coulomb friction 0-3 N m per wheel, sensor latency 0-2 periods, encoders of
                          512-4096 counts per revolution.
``paper_s2r``             ``paper`` with fixed mid-range effects, deterministic (for figures): delay and
                          latency of one period (10 ms), lag 30 ms, Coulomb 1.5 N m, 2048 counts.
``randomized_s2r_slip``   ``randomized_s2r`` on traction-limited rollers, friction coefficient drawn
                          in 0.4 to 0.8 per episode (dusty to clean sealed concrete).
========================  =================================================================================

The delays of the ``_s2r`` presets are whole numbers of the default 10 ms control period (and
of 1, 2, 5 ms); another period that does not divide them is refused. The four harder presets also
draw the start in +-0.1 m and +-0.05 rad around the path, so that
each seed is another episode.

The default torque limit, 30 N m a wheel, is what a 98 kg platform with four geared 400 W motors
could give (about 15 m/s^2 of forward acceleration, far above what tracking needs). The paper shows
no limit; the ``nominal`` preset keeps it out of the way.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.disturbances import Disturbance, encode_disturbances, make_disturbances
from mecanum_gym.plant import Actuator, Sensors, make_actuator, make_sensors
from mecanum_gym.robot import RobotParams
from mecanum_gym.specs import check_fields, check_real, check_value, to_spec
from mecanum_gym.traction import Traction, make_traction
from mecanum_gym.trajectories import Trajectory, evaluate_row, make_trajectory
from mecanum_gym.uncertainty import ParameterUncertainty, make_uncertainty

__all__ = [
    "PRESETS",
    "RIGID_DYNAMICS",
    "EpisodeDraw",
    "Scenario",
    "SensorNoise",
    "make_scenario",
    "reset_options",
]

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
class SensorNoise:
    """Standard deviations of the Gaussian noise on the measurements (0: none).

    :param position: on the measured x and y, m.
    :param heading: on the measured heading, rad.
    :param wheel_speed: on each measured wheel speed, rad/s.
    """

    position: float = 0.0
    heading: float = 0.0
    wheel_speed: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = check_value(getattr(self, f.name), f"sensor_noise.{f.name}")
            if isinstance(value, tuple) or not math.isfinite(value):
                raise ValueError(f"sensor_noise.{f.name} must be a finite number >= 0")
            object.__setattr__(self, f.name, value)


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
        (:class:`~mecanum_gym.plant.Actuator`; default: ideal).
    :param sensors: latency and encoders (:class:`~mecanum_gym.plant.Sensors`; default: exact,
        current measurements).
    :param torque_limit: actuator saturation per wheel, N m; the action 1.0 maps to it.
    :param duration: episode length, s (truncation).
    :param initial_offset: initial pose minus the reference pose at ``t = 0``.
    :param initial_offset_range: half-widths of a uniform random addition to ``initial_offset``.
    :param description: one line for tables and plots.
    :param dynamics: the rigid body model: ``"paper"`` (the paper's ``M qddot + D qdot = u -
        tau_d`` in the wheel speeds, the reproduction) or ``"newton_euler"`` (the rigid body on
        rollers that never slip, with the velocity-product terms; see
        :mod:`mecanum_gym.body_dynamics`). Ignored when ``traction`` is set.
    :param traction: the floor's grip on the rollers (:class:`~mecanum_gym.traction.Traction` or a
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
        """Plain-data form (YAML/JSON); :func:`make_scenario` reads it back."""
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


def _paper(**changes: Any) -> Scenario:
    base = Scenario(
        name="paper",
        trajectory=make_trajectory("circle"),
        disturbances=make_disturbances("paper"),
        description="paper section 4: circle, 1 m start error, 2 sin(t) N m on 10-16 s",
    )
    return replace(base, **changes)


_START_SPREAD = (0.1, 0.1, 0.05)
_RANDOM_PAPER_SINE = {
    "name": "sine",
    "amplitude": [1.0, 3.0],
    "angular_frequency": 1.0,
    "start": 10.0,
    "end": 16.0,
}

PRESETS: dict[str, Scenario] = {
    "paper": _paper(),
    "nominal": _paper(
        name="nominal",
        disturbances=(),
        torque_limit=1000.0,
        description="paper robot and circle, no disturbance, no uncertainty, no limit reached",
    ),
    "randomized": Scenario(
        name="randomized",
        trajectory=make_trajectory("random"),
        disturbances=make_disturbances(
            [
                {
                    "name": "sine",
                    "amplitude": [0.0, 3.0],
                    "angular_frequency": [0.5, 3.0],
                    "phase": [0.0, 6.283185307179586],
                    "start": [5.0, 15.0],
                    "end": [15.0, 25.0],
                },
                {"name": "white_noise", "std": [0.0, 0.5]},
            ]
        ),
        uncertainty=ParameterUncertainty(
            mass=(0.8, 1.6),
            yaw_inertia=(0.8, 1.6),
            wheel_inertia=(0.8, 1.25),
            friction=(0.5, 3.0),
            wheel_radius=(0.97, 1.03),
        ),
        sensor_noise=SensorNoise(position=0.002, heading=0.002, wheel_speed=0.05),
        initial_offset=(0.0, 0.0, 0.0),
        initial_offset_range=(0.3, 0.3, 0.2),
        description="random curve, random plant, disturbance and start, sensor noise",
    ),
    "heavy_payload": _paper(
        name="heavy_payload",
        uncertainty=ParameterUncertainty(mass=(1.3, 1.7), yaw_inertia=(1.3, 1.7)),
        initial_offset_range=_START_SPREAD,
        description="paper with 1.3-1.7x the mass and yaw inertia the model knows",
    ),
    "high_friction": _paper(
        name="high_friction",
        uncertainty=ParameterUncertainty(friction=(3.0, 7.0)),
        initial_offset_range=_START_SPREAD,
        description="paper with 3-7x the nominal wheel friction",
    ),
    "figure_eight": _paper(
        name="figure_eight",
        trajectory=make_trajectory("figure_eight"),
        disturbances=make_disturbances([_RANDOM_PAPER_SINE]),
        initial_offset=(0.0, 0.0, 0.0),
        initial_offset_range=_START_SPREAD,
        description="figure-eight path, paper disturbance of amplitude 1-3 N m",
    ),
    "square": _paper(
        name="square",
        trajectory=make_trajectory("square"),
        disturbances=make_disturbances([_RANDOM_PAPER_SINE]),
        initial_offset=(0.0, 0.0, 0.0),
        initial_offset_range=_START_SPREAD,
        description="square path with sharp corners, paper disturbance of amplitude 1-3 N m",
    ),
    "slippery": _paper(
        name="slippery",
        traction=Traction(friction_coefficient=(0.3, 0.5)),
        description="paper on a slippery floor: rollers with a friction coefficient drawn in 0.3-0.5",
    ),
}


#: The real-robot effects of ``randomized_s2r``, drawn per episode (see the docs' page "Real-robot
#: effects" for where the ranges come from).
S2R_ACTUATOR = Actuator(delay=(0.0, 0.02), time_constant=(0.01, 0.05), coulomb_friction=(0.0, 3.0))
S2R_SENSORS = Sensors(latency=(0.0, 0.02), encoder_counts=(512.0, 4096.0))
PRESETS["randomized_s2r"] = replace(
    PRESETS["randomized"],
    name="randomized_s2r",
    actuator=S2R_ACTUATOR,
    sensors=S2R_SENSORS,
    description="randomized with actuator delay, lag, Coulomb friction, sensor latency and encoders",
)
PRESETS["paper_s2r"] = _paper(
    name="paper_s2r",
    actuator=Actuator(delay=0.01, time_constant=0.03, coulomb_friction=1.5),
    sensors=Sensors(latency=0.01, encoder_counts=2048.0),
    description="paper with 10 ms delay and latency, 30 ms lag, 1.5 N m Coulomb, 2048-count encoders",
)
#: The floors of ``randomized_s2r_slip``: dusty to clean sealed concrete under polyurethane
#: rollers, around the default 0.6 (``slippery``'s 0.3-0.5 is the wet and dusty end).
S2R_TRACTION = Traction(friction_coefficient=(0.4, 0.8))
PRESETS["randomized_s2r_slip"] = replace(
    PRESETS["randomized_s2r"],
    name="randomized_s2r_slip",
    traction=S2R_TRACTION,
    description="randomized_s2r on traction-limited rollers, friction coefficient drawn in 0.4-0.8",
)


def make_scenario(spec: Any = "paper", **overrides: Any) -> Scenario:
    """A scenario from a preset name, a mapping or an instance, with optional field overrides.

    A mapping is ``{"base": "paper", "torque_limit": 50}`` or a full :meth:`Scenario.to_dict`.

    :raises ValueError: unknown preset name or field.
    """
    if isinstance(spec, str):
        if spec not in PRESETS:
            raise ValueError(f"unknown scenario {spec!r}; known: {sorted(PRESETS)}")
        scenario = PRESETS[spec]
    elif isinstance(spec, Scenario):
        scenario = spec
    elif isinstance(spec, Mapping):
        values = dict(spec)
        base = values.pop("base", None)
        scenario = make_scenario(base) if base is not None else Scenario()
        scenario = scenario.with_overrides(**values)
    else:
        raise ValueError(f"a scenario is a preset name, a mapping or a Scenario, got {spec!r}")
    return scenario.with_overrides(**overrides) if overrides else scenario
