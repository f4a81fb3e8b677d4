"""The named scenarios (:data:`PRESETS`), and :func:`make_scenario`, which builds one from plain data.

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
``slippery``              ``paper`` on traction-limited rollers (:mod:`mecanum_gym.scenario.traction`),
                          friction coefficient drawn in 0.3 to 0.5 per episode (wet or dusty concrete).
``randomized_s2r``        ``randomized`` with the real-robot effects (actuator and sensors) drawn per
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

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from mecanum_gym.scenario.actuator import Actuator
from mecanum_gym.scenario.disturbances import make_disturbances
from mecanum_gym.scenario.scenarios import Scenario
from mecanum_gym.scenario.sensors import SensorNoise, Sensors
from mecanum_gym.scenario.traction import Traction
from mecanum_gym.scenario.trajectories import make_trajectory
from mecanum_gym.scenario.uncertainty import ParameterUncertainty

__all__ = ["PRESETS", "S2R_ACTUATOR", "S2R_SENSORS", "S2R_TRACTION", "make_scenario"]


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


def _path(trajectory: str, what: str) -> Scenario:
    """``paper``'s robot on another path from a drawn start, with the paper's sine of a drawn amplitude."""
    return _paper(
        name=trajectory,
        trajectory=make_trajectory(trajectory),
        disturbances=make_disturbances([_RANDOM_PAPER_SINE]),
        initial_offset=(0.0, 0.0, 0.0),
        initial_offset_range=_START_SPREAD,
        description=f"{what}, paper disturbance of amplitude 1-3 N m",
    )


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
    "figure_eight": _path("figure_eight", "figure-eight path"),
    "square": _path("square", "square path with sharp corners"),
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
