"""Controller options: declared once per controller, checked, and reported as plain data.

Each controller declares its options as a mapping ``name -> Option``: a default and a check of
:mod:`mecanum_gym.specs` (``real``, ``whole``, ``flag``, ``one_of``, ``optional``), or :func:`gain`.
:func:`resolve_options` merges the user's values into the defaults, checks every one and raises a
``ValueError`` naming the option (``option 'kp'``) at the first problem. Gains may be a scalar or
a vector of the law's size; the effective value is a tuple of floats of full length, so that
``policy.options`` can be written to YAML or JSON as is.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from mecanum_gym.specs import Check, check_fields, check_vector, real

__all__ = ["Option", "gain", "resolve_options"]


@dataclass(frozen=True)
class Option:
    """One option of a controller.

    :param default: the value when the user gives none (checked like a user's value).
    :param check: ``check(value, where)`` returns the checked value or raises ``ValueError``.
    """

    default: Any
    check: Check


def gain(size: int, *, positive: bool = True) -> Check:
    """A gain given as one number (used on every channel) or as ``size`` numbers.

    :param size: the number of channels of the law (the wheels, or the 3 pose coordinates).
    :param positive: require every entry ``> 0`` (else ``>= 0``).
    """
    entry = real(above=0.0) if positive else real(at_least=0.0)

    def check(value: Any, where: str) -> tuple[float, ...]:
        array = np.asarray(value, dtype=object)
        if array.ndim == 0:
            return (entry(value, where),) * size
        if array.shape != (size,):
            raise ValueError(
                f"{where} must be a number or {size} numbers, got shape {array.shape}: {value!r}"
            )
        return check_vector(list(array), where, size, entry)

    return check


def resolve_options(
    controller: str, declared: Mapping[str, Option], given: Mapping[str, Any]
) -> dict[str, Any]:
    """The effective options: the defaults overridden by ``given``, each one checked.

    :param controller: the controller's name, for messages.
    :param declared: the controller's options.
    :param given: the user's values.
    :raises ValueError: an unknown option (the message lists the known ones) or a bad value.
    """
    check_fields(declared, given, controller, noun="option")
    return {
        name: option.check(given.get(name, option.default), f"option {name!r}")
        for name, option in declared.items()
    }
