"""A training reward that resolves millimetres, computed agent-side from the env's physical info.

The env's own reward, ``exp(-(e_p / 0.1 m)^2 - ...)``, is flat near zero error: between 1 and
10 mm of position error it changes by 1 %, less than the effort term, so an agent trained on it
cannot tell a millimetre-accurate correction from none. :class:`TrackingReward` replaces it for
training, batched, from the true pose and reference of the step (``info["pose"]``,
``info["reference"]``) and the applied actions:

::

    r = max(0, 1 - log(1 + (e_p / s_p)^2 + (e_phi / s_phi)^2) / log(1 + (e_0 / s_p)^2))
        - w_u mean(a^2) / u_ref - w_du mean(|a - a_prev|) / du_ref

with ``e_p`` the true position error (m), ``e_phi`` the wrapped heading error (rad), ``a`` the
applied normalised torques (means over the four wheels) and ``a_prev`` those of the previous step
of the episode (no rate term at its first step). The log term's slope is largest around
``e_p = s_p`` (2 mm by default) and it still changes by 0.16 between 5 and 10 mm; the tracking
part is 1 at zero error and reaches 0 at ``e_0`` (10 cm), so a step is never worth less than
leaving the episode by termination. The effort and rate terms are relative to references that a
config sets to a comparator's mean squared action and mean absolute action change (its
``control_energy / (duration * 4 * torque_limit^2)`` and ``chattering / torque_limit``), so
``w_u = 0.1`` costs 0.1 a step at the comparator's effort.

That is ``form="log"``, the default. ``form="quadratic"`` replaces the tracking part by
``max(0, 1 - ((e_p / s_p)^2 + (e_phi / s_phi)^2) / (e_0 / s_p)^2)``, whose mean over an episode
falls with the mean squared error that an RMSE measures. Past ``s_p`` the log form is close to
``2 log e_p``: it pays the same for shrinking an error by a given fraction at every size, as much
for a small error as for a large one, which an RMSE does not.

It lives agent-side (the residual wrappers apply it) rather than in the compiled kernel, which
keeps the env's reward and its documented contract unchanged; evaluation never reads rewards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.specs import Checked, checked, one_of, real

__all__ = ["FORMS", "TrackingReward"]

#: The forms of the tracking part.
FORMS = ("log", "quadratic")


#: A scale or reference is a finite number > 0; a weight >= 0.
_POSITIVE = real(above=0.0)
_WEIGHT = real(at_least=0.0)


@dataclass(frozen=True)
class TrackingReward(Checked):
    """The training reward above, batched.

    :param form: ``"log"`` or ``"quadratic"``, the tracking part above.
    :param position_scale: ``s_p``, m.
    :param heading_scale: ``s_phi``, rad.
    :param zero_error: ``e_0``, m: the position error at which the tracking part reaches 0.
    :param effort_weight: ``w_u``.
    :param effort_reference: ``u_ref``, the mean squared normalised torque that costs ``w_u``.
    :param rate_weight: ``w_du``.
    :param rate_reference: ``du_ref``, the mean absolute normalised torque change that costs ``w_du``.
    :raises ValueError: an unknown form, a field that is not a finite number, a scale or reference
        <= 0, a weight < 0, or ``zero_error <= position_scale``.
    """

    prefix = "training_reward"

    form: str = checked("log", one_of(*FORMS))
    position_scale: float = checked(0.002, _POSITIVE)
    heading_scale: float = checked(0.01, _POSITIVE)
    zero_error: float = checked(0.1, _POSITIVE)
    effort_weight: float = checked(0.0, _WEIGHT)
    effort_reference: float = checked(1.0, _POSITIVE)
    rate_weight: float = checked(0.0, _WEIGHT)
    rate_reference: float = checked(1.0, _POSITIVE)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.zero_error <= self.position_scale:
            raise ValueError(
                f"training_reward.zero_error ({self.zero_error!r}) must be > position_scale "
                f"({self.position_scale!r})"
            )

    def __call__(
        self,
        pose: NDArray[np.floating],
        reference: NDArray[np.floating],
        applied: NDArray[np.floating],
        previous: NDArray[np.floating],
    ) -> NDArray[np.float64]:
        """The rewards ``(B,)`` of a batch of steps.

        :param pose: ``(B, 3)`` true poses after the step (``info["pose"]``).
        :param reference: ``(B, 3)`` reference poses (``info["reference"]``).
        :param applied: ``(B, 4)`` the normalised torques applied at the step.
        :param previous: ``(B, 4)`` those of the step before, NaN rows at an episode's first step.
        """
        error = np.asarray(reference, dtype=np.float64) - np.asarray(pose, dtype=np.float64)
        heading = (error[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        shaped = (np.hypot(error[:, 0], error[:, 1]) / self.position_scale) ** 2
        shaped += (heading / self.heading_scale) ** 2
        zero = (self.zero_error / self.position_scale) ** 2
        if self.form == "log":
            tracking = np.maximum(0.0, 1.0 - np.log1p(shaped) / math.log1p(zero))
        else:
            tracking = np.maximum(0.0, 1.0 - shaped / zero)
        applied = np.asarray(applied, dtype=np.float64)
        effort = np.mean(applied**2, axis=1) / self.effort_reference
        change = np.mean(np.abs(applied - np.asarray(previous, dtype=np.float64)), axis=1)
        rate = np.where(np.isnan(change), 0.0, change) / self.rate_reference
        return tracking - self.effort_weight * effort - self.rate_weight * rate
