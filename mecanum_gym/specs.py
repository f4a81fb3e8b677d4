"""Named parameter objects built from plain data (a name and keyword values, as YAML gives them).

Trajectories and disturbances are small frozen dataclasses with a class-level ``name``. Any float
field may be given as a pair ``[low, high]``: it is then drawn uniformly at every reset from the
env's ``np_random``, in field order.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import fields, is_dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np

__all__ = [
    "Named",
    "Range",
    "build",
    "check_effect",
    "check_fields",
    "check_real",
    "check_value",
    "draw",
    "make_from",
    "plain_data",
    "sample_ranges",
    "to_spec",
]

Range = tuple[float, float]
"""A ``(low, high)`` pair drawn uniformly at each reset."""

T = TypeVar("T", bound="Named")
D = TypeVar("D")


class Named:
    """Base of the named parameter objects; subclasses are frozen dataclasses."""

    name: ClassVar[str]
    #: Fields that may be negative (all other numbers must be >= 0).
    signed: ClassVar[frozenset[str]] = frozenset()
    #: Fields that are not numbers and are validated by the subclass.
    not_numbers: ClassVar[frozenset[str]] = frozenset()

    def __post_init__(self) -> None:
        for field in fields(self):  # type: ignore[arg-type]
            if field.name in self.not_numbers:
                continue
            value = check_value(
                getattr(self, field.name),
                f"{self.name}.{field.name}",
                signed=field.name in self.signed,
            )
            object.__setattr__(self, field.name, value)


def check_real(value: Any, where: str, *, finite: bool = True) -> float:
    """``value`` as a float, after checking that it is a real number and not a bool.

    :param where: the value's name, for the messages.
    :param finite: refuse infinities too (NaN is always refused).
    :raises ValueError: naming ``where``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{where} must be a real number, got {value!r}")
    value = float(value)
    if math.isnan(value) or (finite and math.isinf(value)):
        raise ValueError(f"{where} must be {'finite' if finite else 'a number, not NaN'}, got {value!r}")
    return value


def check_value(value: Any, where: str, *, signed: bool = False, allow_range: bool = True) -> float | Range:
    """Validate a number or a ``[low, high]`` range and return it as a float or a float pair."""
    if isinstance(value, (list, tuple, np.ndarray)):
        if not allow_range:
            raise ValueError(f"{where} must be a single number, got {value!r}")
        if len(value) != 2:
            raise ValueError(f"{where} as a range must be [low, high], got {value!r}")
        low, high = (check_value(v, where, signed=signed, allow_range=False) for v in value)
        if low > high:  # type: ignore[operator]
            raise ValueError(f"{where} range has low > high: {value!r}")
        return (low, high)  # type: ignore[return-value]
    value = check_real(value, where, finite=False)
    if not signed and value < 0.0:
        raise ValueError(f"{where} must be >= 0, got {value!r}")
    return value


def check_fields(
    known: type | Iterable[str], values: Any, where: str, *, noun: str = "field"
) -> dict[str, Any]:
    """``values`` as a dict, after checking that it is a mapping whose keys are all ``known``.

    :param known: a dataclass (its fields are known) or the known names.
    :param where: what ``values`` describes, for the messages ("uncertainty", "config").
    :param noun: what an entry is called in the messages.
    :raises ValueError: not a mapping, or an unknown entry (the message lists the known ones).
    """
    if not isinstance(values, Mapping):
        raise ValueError(f"{where} must be a mapping, got {values!r}")
    names = {f.name for f in fields(known)} if is_dataclass(known) else set(known)  # type: ignore[arg-type]
    unknown = set(values) - names
    if unknown:
        raise ValueError(f"unknown {where} {noun}(s) {sorted(unknown)}; known: {sorted(names)}")
    return dict(values)


def draw(value: float | Range, rng: np.random.Generator) -> float:
    """A fixed value as is; a range drawn uniformly."""
    if isinstance(value, tuple):
        return float(rng.uniform(value[0], value[1]))
    return value


def build(spec: Any, registry: Mapping[str, type[T]], what: str) -> T:
    """Build a named object from a name, a mapping ``{"name": ..., **fields}`` or an instance.

    :param spec: the specification.
    :param registry: allowed names and their classes.
    :param what: the kind of object, for error messages ("trajectory", "disturbance").
    :raises ValueError: unknown name or field.
    """
    if isinstance(spec, tuple(registry.values())):
        return spec  # type: ignore[return-value]
    if isinstance(spec, str):
        spec = {"name": spec}
    if not isinstance(spec, Mapping):
        raise ValueError(f"a {what} is a name or a mapping with a 'name', got {spec!r}")
    values = dict(spec)
    name = values.pop("name", None)
    if name not in registry:
        raise ValueError(f"unknown {what} {name!r}; known: {sorted(registry)}")
    cls = registry[name]
    return cls(**check_fields(cls, values, f"{what} {name!r}"))


def to_spec(obj: Named) -> dict[str, Any]:
    """The plain-data form of a named object (inverse of :func:`build`)."""
    out: dict[str, Any] = {"name": obj.name}
    for field in fields(obj):  # type: ignore[arg-type]
        value = getattr(obj, field.name)
        out[field.name] = list(value) if isinstance(value, tuple) else value
    return out


def check_effect(obj: Any, where: str, optional: str) -> None:
    """Validate each field of ``obj``: a finite number >= 0 or a range; ``optional`` is None or > 0."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        name = f"{where}.{f.name}"
        if value is None and f.name == optional:
            continue
        value = check_value(value, name)
        low, high = value if isinstance(value, tuple) else (value, value)
        if not math.isfinite(high):
            raise ValueError(f"{name} must be finite, got {getattr(obj, f.name)!r}")
        if f.name == optional and low <= 0.0:
            raise ValueError(f"{name} must be > 0, got {getattr(obj, f.name)!r}")
        object.__setattr__(obj, f.name, value)


def sample_ranges(obj: D, rng: np.random.Generator) -> D:
    """A copy of the dataclass ``obj`` with every range drawn from ``rng``, in field order.

    ``obj`` itself if it has no range; ``None`` fields stay ``None``.
    """
    values = {f.name: getattr(obj, f.name) for f in fields(obj)}  # type: ignore[arg-type]
    if not any(isinstance(v, tuple) for v in values.values()):
        return obj
    drawn: dict[str, Any] = {k: v if v is None else draw(v, rng) for k, v in values.items()}
    return type(obj)(**drawn)


def plain_data(obj: Any) -> dict[str, Any]:
    """The fields of the dataclass ``obj`` as a dict, ranges as lists (for YAML and JSON)."""
    return {f.name: (list(v) if isinstance(v := getattr(obj, f.name), tuple) else v) for f in fields(obj)}


def make_from(cls: type[D], spec: Any, where: str) -> D:
    """An instance of the dataclass ``cls`` from ``None`` (its defaults), a mapping of fields or an instance.

    :param where: what ``spec`` describes, for the messages.
    :raises ValueError: not a mapping, an unknown field or an invalid value.
    """
    if spec is None:
        return cls()
    if isinstance(spec, cls):
        return spec
    return cls(**check_fields(cls, spec, where))
