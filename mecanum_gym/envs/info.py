"""What the env's ``info`` holds: one table from which every consumer derives its keys.

The single env's ``info``, the vector env's ``infos`` (each key with its ``_key`` mask) and the
metrics' record fields (:data:`mecanum_gym.evaluation.metrics.RECORD_FIELDS`) are built from
:data:`INFO_FIELDS`, in its order. ``termination_reason`` is added at the end of a terminated
episode.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["INFO_FIELDS", "InfoField"]


@dataclass(frozen=True)
class InfoField:
    """One entry of ``info``.

    :param shape: its shape per robot (``()`` for a scalar, given as a Python float or bool).
    :param dtype: ``np.float64`` or ``np.bool_``.
    :param unit: its unit.
    :param description: one line.
    """

    shape: tuple[int, ...]
    dtype: type
    unit: str
    description: str


INFO_FIELDS: dict[str, InfoField] = {
    "time": InfoField((), np.float64, "s", "time of the record"),
    "pose": InfoField((3,), np.float64, "m, m, rad", "true pose (x, y, phi)"),
    "reference": InfoField((3,), np.float64, "m, m, rad", "reference pose (x_d, y_d, phi_d)"),
    "wheel_speeds": InfoField((4,), np.float64, "rad/s", "true wheel speeds"),
    "torque_command": InfoField(
        (4,), np.float64, "N m", "torque commanded at the last step, after saturation"
    ),
    "torque": InfoField(
        (4,),
        np.float64,
        "N m",
        "mean motor torque at the wheels over the last step (after delay, lag, limits)",
    ),
    "disturbance": InfoField((4,), np.float64, "N m", "mean disturbance torque over the last step"),
    "windowed_disturbance": InfoField(
        (4,),
        np.float64,
        "N m",
        "the same of the deterministic (windowed) disturbance terms, white noise left out",
    ),
    "saturated": InfoField((), np.bool_, "", "some wheel's commanded torque was at the limit, |a| >= 1"),
    "body_velocity": InfoField((3,), np.float64, "m/s, m/s, rad/s", "true body-frame velocity (vx, vy, w)"),
    "wheel_slip": InfoField(
        (4,),
        np.float64,
        "m/s",
        "slip velocity along each roller axis, (R / sqrt2) (J v - qdot); 0 on rollers that never slip",
    ),
    "traction_force": InfoField(
        (4,),
        np.float64,
        "N",
        "mean force of the floor along each roller axis over the last step (0 under the paper's model)",
    ),
}
"""Every key of ``info`` (but ``termination_reason``), in order."""
