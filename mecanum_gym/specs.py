"""The one validation scheme of plain data: checks that name what they refuse, and objects built from them.

Every number, count, flag and choice a user gives (a scenario field, an effect, an env argument, a
controller option, a training-config key) is checked by one of the functions here, which return
the value in its canonical type or raise ``ValueError`` naming it: ``check_real``, ``check_int``,
``check_bool``, ``check_choice``, ``check_value`` (a number or a ``[low, high]`` range, drawn
uniformly at every reset from the env's ``np_random``, in field order) and ``check_vector``.

A :data:`Check` is such a function with its bounds bound (:func:`real`, :func:`whole`, :func:`flag`,
:func:`one_of`, :func:`number_or_range`, :func:`optional`, :func:`vector`); it is called as
``check(value, where)``. A frozen dataclass derived from :class:`Checked` declares each field's
check beside its default (:func:`checked`) and is validated by the base class, once; an option table
(``baselines.options``) holds checks too. Trajectories and disturbances are :class:`Named` objects
with a class-level ``name``, built from a name and keyword values as YAML gives them (:func:`build`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import MISSING, field, fields, is_dataclass
from typing import Any, ClassVar, Self, TypeVar

import numpy as np

__all__ = [
    "Check",
    "Checked",
    "Named",
    "Number",
    "Range",
    "Sampled",
    "build",
    "check_bool",
    "check_choice",
    "check_fields",
    "check_int",
    "check_real",
    "check_value",
    "check_vector",
    "checked",
    "draw",
    "flag",
    "make_from",
    "mapping",
    "nested",
    "number_or_range",
    "one_of",
    "optional",
    "plain_data",
    "real",
    "sample_ranges",
    "text",
    "to_spec",
    "vector",
    "whole",
]

Range = tuple[float, float]
"""A ``(low, high)`` pair drawn uniformly at each reset."""

Number = float | Range
"""A field that is a number or a range."""

Check = Callable[[Any, str], Any]
"""``check(value, where)``: the value in its canonical type, or ``ValueError`` naming ``where``."""

T = TypeVar("T", bound="Named")
D = TypeVar("D")

#: The key of a field's check in its ``dataclasses.field`` metadata.
_CHECK = "check"
_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1


def _check_bounds(
    value: float, where: str, above: float | None, at_least: float | None, at_most: float | None
) -> None:
    if at_least is not None and not value >= at_least:
        raise ValueError(f"{where} must be >= {at_least:g}, got {value!r}")
    if above is not None and not value > above:
        raise ValueError(f"{where} must be > {above:g}, got {value!r}")
    if at_most is not None and not value <= at_most:
        raise ValueError(f"{where} must be <= {at_most:g}, got {value!r}")


def check_real(
    value: Any,
    where: str,
    *,
    finite: bool = True,
    above: float | None = None,
    at_least: float | None = None,
    at_most: float | None = None,
) -> float:
    """``value`` as a float, after checking that it is a real number (not a bool) within its bounds.

    :param where: the value's name, for the messages.
    :param finite: refuse infinities too (NaN is always refused).
    :param above: refuse values ``<= above``.
    :param at_least: refuse values ``< at_least``.
    :param at_most: refuse values ``> at_most``.
    :raises ValueError: naming ``where``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{where} must be a real number, got {value!r}")
    try:
        number = float(value)
    except OverflowError:  # an int beyond the float range
        raise ValueError(f"{where} must be finite, got {value!r}") from None
    if math.isnan(number) or (finite and math.isinf(number)):
        raise ValueError(f"{where} must be {'finite' if finite else 'a number, not NaN'}, got {number!r}")
    _check_bounds(number, where, above, at_least, at_most)
    return number


def check_int(value: Any, where: str, *, at_least: int | None = None, at_most: int | None = None) -> int:
    """``value`` as an int, after checking that it is a whole number (an int of 64 bits, no bool) in bounds.

    :raises ValueError: naming ``where``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{where} must be a whole number, got {value!r}")
    number = int(value)
    if not _INT64_MIN <= number <= _INT64_MAX:  # every count ends up in numpy's or numba's int64
        raise ValueError(f"{where} must be a whole number of 64 bits, got {number!r}")
    if at_least is not None and number < at_least:
        raise ValueError(f"{where} must be a whole number >= {at_least}, got {number!r}")
    if at_most is not None and number > at_most:
        raise ValueError(f"{where} must be a whole number <= {at_most}, got {number!r}")
    return number


def check_bool(value: Any, where: str) -> bool:
    """``value`` as a bool, after checking that it is ``True`` or ``False``.

    :raises ValueError: naming ``where``.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{where} must be true or false, got {value!r}")
    return bool(value)


def check_choice(value: Any, where: str, choices: Iterable[str]) -> str:
    """``value``, after checking that it is one of the names ``choices``.

    :raises ValueError: naming ``where`` and the choices.
    """
    allowed = list(choices)
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{where} must be one of {allowed}, got {value!r}")
    return value


def check_value(
    value: Any,
    where: str,
    *,
    signed: bool = False,
    finite: bool = True,
    above: float | None = None,
    allow_range: bool = True,
) -> float | Range:
    """A number or a ``[low, high]`` range, as a float or a float pair; every end is checked alike.

    :param signed: allow negative values (else every end must be >= 0).
    :param finite: refuse infinities (NaN is always refused).
    :param above: refuse ends ``<= above``.
    :param allow_range: refuse a range.
    :raises ValueError: naming ``where``.
    """
    if isinstance(value, (list, tuple, np.ndarray)):
        if not allow_range:
            raise ValueError(f"{where} must be a single number, got {value!r}")
        if len(value) != 2:
            raise ValueError(f"{where} as a range must be [low, high], got {value!r}")
        low, high = (
            check_value(v, where, signed=signed, finite=finite, above=above, allow_range=False) for v in value
        )
        if low > high:  # type: ignore[operator]
            raise ValueError(f"{where} range has low > high: {value!r}")
        return (low, high)  # type: ignore[return-value]
    return check_real(value, where, finite=finite, above=above, at_least=None if signed else 0.0)


def check_vector(value: Any, where: str, size: int, item: Check) -> tuple[Any, ...]:
    """``value`` as a tuple of ``size`` entries, entry ``i`` checked by ``item`` as ``where[i]``.

    :raises ValueError: not a sequence of ``size`` entries, or a bad entry.
    """
    if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != size:
        raise ValueError(f"{where} must be {size} numbers, got {value!r}")
    return tuple(item(v, f"{where}[{i}]") for i, v in enumerate(value))


def real(
    *,
    finite: bool = True,
    above: float | None = None,
    at_least: float | None = None,
    at_most: float | None = None,
) -> Check:
    """The check of a real number (:func:`check_real` with these bounds)."""

    def check(value: Any, where: str) -> float:
        return check_real(value, where, finite=finite, above=above, at_least=at_least, at_most=at_most)

    return check


def whole(*, at_least: int | None = None, at_most: int | None = None) -> Check:
    """The check of a whole number (:func:`check_int` with these bounds)."""

    def check(value: Any, where: str) -> int:
        return check_int(value, where, at_least=at_least, at_most=at_most)

    return check


def text() -> Check:
    """The check of a string (a name, a description)."""

    def check(value: Any, where: str) -> str:
        if not isinstance(value, str):
            raise ValueError(f"{where} must be a string, got {value!r}")
        return value

    return check


def mapping() -> Check:
    """The check of a mapping (options, keyword arguments), returned as a new dict."""

    def check(value: Any, where: str) -> dict[Any, Any]:
        if not isinstance(value, Mapping):
            raise ValueError(f"{where} must be a mapping, got {value!r}")
        return dict(value)

    return check


def flag() -> Check:
    """The check of ``True`` or ``False`` (:func:`check_bool`)."""
    return check_bool


def one_of(*choices: str) -> Check:
    """The check of one of the names ``choices`` (:func:`check_choice`)."""

    def check(value: Any, where: str) -> str:
        return check_choice(value, where, choices)

    return check


def number_or_range(*, signed: bool = False, finite: bool = True, above: float | None = None) -> Check:
    """The check of a number or a ``[low, high]`` range (:func:`check_value` with these bounds)."""

    def check(value: Any, where: str) -> float | Range:
        return check_value(value, where, signed=signed, finite=finite, above=above)

    return check


def optional(inner: Check) -> Check:
    """``None`` (the feature is off), or what ``inner`` accepts."""

    def check(value: Any, where: str) -> Any:
        return None if value is None else inner(value, where)

    return check


def vector(size: int, item: Check) -> Check:
    """The check of ``size`` entries, each checked by ``item`` (:func:`check_vector`)."""

    def check(value: Any, where: str) -> tuple[Any, ...]:
        return check_vector(value, where, size, item)

    return check


def nested(cls: type[Checked], *, optional: bool = False) -> Check:
    """The check of a part: an instance of ``cls`` or a mapping of its fields (``None`` if ``optional``)."""

    def check(value: Any, where: str) -> Any:
        if value is None and optional:
            return None
        return value if isinstance(value, cls) else cls.from_dict(value)

    return check


def checked(
    default: Any = MISSING, check: Check | None = None, *, factory: Callable[[], Any] | None = None
) -> Any:
    """A dataclass field of a :class:`Checked` class: its default (or default ``factory``) and its check."""
    assert check is not None, "a checked field needs its check"
    if factory is not None:
        return field(default_factory=factory, metadata={_CHECK: check})
    return field(default=default, metadata={_CHECK: check})


class Checked:
    """Base of the frozen dataclasses whose fields carry their check (:func:`checked`).

    After ``__init__``, every checked field is replaced by what its check returns (a float for a
    number, a tuple for a range...), in field order; the first bad value raises ``ValueError``
    naming ``PREFIX.FIELD``. A subclass's own ``__post_init__`` calls this one first, then checks
    what depends on several fields.
    """

    #: What the fields' names are prefixed with in the messages ("" for none).
    prefix: ClassVar[str] = ""

    def _field_name(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            check = f.metadata.get(_CHECK)
            if check is not None:
                object.__setattr__(self, f.name, check(getattr(self, f.name), self._field_name(f.name)))

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (YAML, JSON): the fields, ranges and pairs as lists."""
        return plain_data(self)

    @classmethod
    def from_dict(cls, values: Any) -> Self:
        """From plain data: a mapping of some of the fields (as YAML gives it).

        :raises ValueError: not a mapping, an unknown key or an invalid value.
        """
        return cls(**check_fields(cls, values, cls.prefix or cls.__name__, noun="key"))


class Sampled(Checked):
    """A :class:`Checked` dataclass whose numbers may be ranges, drawn for each episode."""

    def sample(self: D, rng: np.random.Generator) -> D:
        """The object of one episode: every range drawn from ``rng``, in field order (itself if none)."""
        return sample_ranges(self, rng)


class Named(Checked):
    """Base of the named parameter objects (trajectories, disturbances); subclasses are frozen dataclasses.

    Their fields are named ``NAME.FIELD`` in the messages.
    """

    name: ClassVar[str]

    def _field_name(self, name: str) -> str:
        return f"{self.name}.{name}"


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
        raise ValueError(f"unknown {where} {noun}(s) {sorted(map(str, unknown))}; known: {sorted(names)}")
    return dict(values)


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


def draw(value: float | Range, rng: np.random.Generator) -> float:
    """A fixed value as is; a range drawn uniformly."""
    if isinstance(value, tuple):
        return float(rng.uniform(value[0], value[1]))
    return value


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
    """The fields of the dataclass ``obj`` as a dict, ranges and pairs as lists (for YAML and JSON)."""
    return {f.name: (list(v) if isinstance(v := getattr(obj, f.name), tuple) else v) for f in fields(obj)}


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
    if not isinstance(name, str) or name not in registry:
        raise ValueError(f"unknown {what} {name!r}; known: {sorted(registry)}")
    cls = registry[name]
    return cls(**check_fields(cls, values, f"{what} {name!r}"))


def to_spec(obj: Named) -> dict[str, Any]:
    """The plain-data form of a named object (inverse of :func:`build`)."""
    return {"name": obj.name, **plain_data(obj)}
