"""Controller options: declared once per controller, checked, and reported as plain data.

Each controller declares its options as a mapping ``name -> Option``. :func:`resolve_options`
merges the user's values into the defaults, checks every one (shape, finiteness, sign, allowed
choices) and raises a ``ValueError`` naming the option at the first problem. Gains may be a scalar
or a vector of the law's size; the effective value is a tuple of floats of full length, so that
``policy.options`` can be written to YAML or JSON as is.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from mecanum_gym.specs import check_fields, check_real

__all__ = [
    "Option",
    "choice",
    "count",
    "flag",
    "gain",
    "number",
    "optional_number",
    "resolve_options",
]

Checker = Callable[[str, Any], Any]


@dataclass(frozen=True)
class Option:
    """One option of a controller.

    :param default: the value when the user gives none (checked like a user's value).
    :param check: ``check(name, value)`` returns the checked value or raises ``ValueError``.
    """

    default: Any
    check: Checker


def _real(name: str, value: Any) -> float:
    return check_real(value, f"option {name!r}")


def _signed(name: str, value: float, positive: bool) -> float:
    if positive and value <= 0.0:
        raise ValueError(f"option {name!r} must be > 0, got {value!r}")
    if not positive and value < 0.0:
        raise ValueError(f"option {name!r} must be >= 0, got {value!r}")
    return value


def gain(size: int, *, positive: bool = True) -> Checker:
    """A gain given as one number (used on every channel) or as ``size`` numbers.

    :param size: the number of channels of the law (4 wheels, or 3 pose coordinates).
    :param positive: require every entry ``> 0`` (else ``>= 0``).
    """

    def check(name: str, value: Any) -> tuple[float, ...]:
        array = np.asarray(value, dtype=object)
        if array.ndim == 0:
            return (_signed(name, _real(name, value), positive),) * size
        if array.shape != (size,):
            raise ValueError(
                f"option {name!r} must be a number or {size} numbers, got shape {array.shape}: {value!r}"
            )
        return tuple(_signed(name, _real(name, v), positive) for v in array)

    return check


def number(*, positive: bool = True, at_most: float | None = None) -> Checker:
    """One real number, ``> 0`` (or ``>= 0`` with ``positive=False``), optionally ``<= at_most``."""

    def check(name: str, value: Any) -> float:
        value = _signed(name, _real(name, value), positive)
        if at_most is not None and value > at_most:
            raise ValueError(f"option {name!r} must be <= {at_most}, got {value!r}")
        return value

    return check


def optional_number() -> Checker:
    """``None`` (the feature is off) or a number ``> 0``."""
    positive = number()

    def check(name: str, value: Any) -> float | None:
        return None if value is None else positive(name, value)

    return check


def count(*, at_least: int = 1) -> Checker:
    """A whole number ``>= at_least``."""

    def check(name: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
            raise ValueError(f"option {name!r} must be a whole number, got {value!r}")
        if value < at_least:
            raise ValueError(f"option {name!r} must be >= {at_least}, got {value!r}")
        return int(value)

    return check


def choice(*allowed: str) -> Checker:
    """One of the names ``allowed``."""

    def check(name: str, value: Any) -> str:
        if value not in allowed:
            raise ValueError(f"option {name!r} must be one of {list(allowed)}, got {value!r}")
        return str(value)

    return check


def flag() -> Checker:
    """``True`` or ``False``."""

    def check(name: str, value: Any) -> bool:
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"option {name!r} must be True or False, got {value!r}")
        return bool(value)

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
    return {name: option.check(name, given.get(name, option.default)) for name, option in declared.items()}
