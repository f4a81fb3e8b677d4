"""Tracking metrics of an episode, from its ``info`` records, and their aggregate over episodes.

Every metric is computed from the env's ``info`` dicts (physical units), never from the normalised
observation, so a scripted and a learned policy are scored by the same numbers.

Conventions
-----------
An episode of ``N`` steps has ``N + 1`` records: the one of ``reset`` (time 0) and one per step.
The ``torque``, ``windowed_disturbance`` and ``saturated`` of record ``k >= 1`` describe step
``k``, from ``t_{k-1}`` to ``t_k``; those of the reset record describe no step and are left out.
The effort metrics (``control_energy``, ``peak_torque``, ``chattering``) use ``info["torque"]``,
the mean motor torque at the wheels over each step (after the actuator's delay, lag and
torque-speed line; without them, the held command). Errors are sampled at every record, the
reset one included.

=======================  =========  =============================================================
metric                   unit       definition
=======================  =========  =============================================================
``position_rmse``        m          ``sqrt(mean_k e_k^2)``, ``e_k = ||(x_d, y_d) - (x, y)||``
``heading_rmse``         rad        RMS of ``phi_d - phi`` wrapped to ``[-pi, pi)``
``max_position_error``   m          ``max_k e_k``
``iae``                  m s        ``integral |e| dt`` (trapezoidal rule over the records)
``disturbance_rmse``     m          ``position_rmse`` over the records of the disturbance window
``disturbance_max``      m          ``max_position_error`` over the disturbance window
``settled_rmse``         m          ``position_rmse`` over the records with ``t >= settle_time``
``control_energy``       N^2 m^2 s  ``sum_k ||u_k||^2 (t_k - t_{k-1})``, ``u_k`` the step's mean wheel torque
``peak_torque``          N m        ``max_k max_j |u_kj|``
``saturation_fraction``  1          fraction of the steps at the torque limit (see below)
``chattering``           N m        ``mean_k mean_j |u_kj - u_(k-1)j|`` over consecutive steps
``mean_slip``            m/s        ``mean_k mean_j |s_kj|`` of the slip velocities ``info["wheel_slip"]``
``sliding_fraction``     1          fraction of the steps with a wheel sliding, ``|s_kj| >``
                                    :data:`SLIDING_SPEED`
``terminated``           1          1 if the episode ended early (error bound, non-finite state)
``duration``             s          time of the last record
=======================  =========  =============================================================

The disturbance window is, by default, inferred per episode from the deterministic, windowed
disturbance terms (sine, step, impulse, square wave; ``info["windowed_disturbance"]``): from the
first to the last record whose step had a non-zero such torque (any wheel). White noise is left
out: it acts from ``t = 0`` in the ``randomized`` preset, where it would make the window the
whole episode and ``disturbance_rmse`` the start transient. Without a windowed term, the two
window metrics are NaN unless a window is given.
A window given as ``(start, end)`` seconds takes the records with ``start <= t <= end`` instead
(times within :data:`TIME_TOLERANCE` of a bound count as inside). ``settled_rmse`` leaves out the
start transient: the paper's robot starts 1 m off the path and needs a few seconds to reach it,
hence the default :data:`DEFAULT_SETTLE_TIME` of 5 s. An episode that terminated early is scored
on the records it has; ``terminated`` and ``duration`` tell.

A step is saturated if the env clipped an action entry (``info["saturated"]``) or, when the
``torque_limit`` is given, if a wheel torque reached it: policies that clip their own action to
``[-1, 1]`` (the scripted controllers, SB3 models) never get clipped by the env, yet run at the
limit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mecanum_gym.envs.info import INFO_FIELDS
from mecanum_gym.specs import check_real

__all__ = [
    "DEFAULT_SETTLE_TIME",
    "MAIN_METRICS",
    "METRICS",
    "RECORD_FIELDS",
    "SLIDING_SPEED",
    "TIME_TOLERANCE",
    "EpisodeRecorder",
    "Metric",
    "aggregate_metrics",
    "batch_metrics",
    "episode_metrics",
    "heading_errors",
    "inferred_disturbance_window",
    "position_errors",
]

DEFAULT_SETTLE_TIME = 5.0
"""s: the start transient that ``settled_rmse`` leaves out."""

TIME_TOLERANCE = 1e-9
"""s: record times this close to a window bound or the settle time count as inside."""

RECORD_FIELDS: dict[str, tuple[int, ...]] = {key: field.shape for key, field in INFO_FIELDS.items()}
"""The ``info`` entries an :class:`EpisodeRecorder` keeps, with their shape per record (all of
:data:`mecanum_gym.envs.info.INFO_FIELDS`)."""

_METRIC_INPUTS = ("time", "pose", "reference", "torque", "windowed_disturbance", "saturated", "wheel_slip")

SLIDING_SPEED = 0.05
"""m/s: a wheel whose slip velocity exceeds it slides (2.5 slip scales of the default friction
curve, where the floor gives 98.7 % of its grip)."""


@dataclass(frozen=True)
class Metric:
    """What a metric means, for tables and for the worst-case aggregate.

    :param unit: its unit.
    :param description: one line.
    :param higher_is_worse: whether a larger value is a worse episode (False for ``duration``).
    """

    unit: str
    description: str
    higher_is_worse: bool = True


METRICS: dict[str, Metric] = {
    "position_rmse": Metric("m", "RMS position error"),
    "heading_rmse": Metric("rad", "RMS heading error"),
    "max_position_error": Metric("m", "maximum position error"),
    "iae": Metric("m s", "integral of the absolute position error"),
    "disturbance_rmse": Metric("m", "RMS position error in the disturbance window"),
    "disturbance_max": Metric("m", "maximum position error in the disturbance window"),
    "settled_rmse": Metric("m", "RMS position error after the settle time"),
    "control_energy": Metric("N^2 m^2 s", "integral of the squared torque norm"),
    "peak_torque": Metric("N m", "largest absolute wheel torque"),
    "saturation_fraction": Metric("1", "fraction of steps with a clipped action or a torque at the limit"),
    "chattering": Metric("N m", "mean absolute torque change between steps"),
    "mean_slip": Metric("m/s", "mean absolute slip velocity of the wheels"),
    "sliding_fraction": Metric("1", "fraction of steps with a wheel sliding"),
    "terminated": Metric("1", "1 if the episode ended early"),
    "duration": Metric("s", "time of the last record", higher_is_worse=False),
}
"""Every metric :func:`episode_metrics` returns, in its order."""

MAIN_METRICS: tuple[str, ...] = (
    "position_rmse",
    "settled_rmse",
    "disturbance_rmse",
    "disturbance_max",
    "control_energy",
    "chattering",
    "saturation_fraction",
)
"""The metrics that summary tables show."""


def position_errors(pose: ArrayLike, reference: ArrayLike) -> NDArray[np.float64]:
    """Euclidean position error ``||(x_d, y_d) - (x, y)||`` over the last axis of ``(..., 3)`` poses."""
    diff = np.asarray(reference, dtype=np.float64)[..., :2] - np.asarray(pose, dtype=np.float64)[..., :2]
    return np.hypot(diff[..., 0], diff[..., 1])


def heading_errors(pose: ArrayLike, reference: ArrayLike) -> NDArray[np.float64]:
    """Heading error ``phi_d - phi`` wrapped to ``[-pi, pi)``, over the last axis of ``(..., 3)`` poses."""
    diff = np.asarray(reference, dtype=np.float64)[..., 2] - np.asarray(pose, dtype=np.float64)[..., 2]
    return (diff + math.pi) % (2.0 * math.pi) - math.pi


def inferred_disturbance_window(time: ArrayLike, disturbance: ArrayLike) -> tuple[float, float] | None:
    """The default disturbance window of one episode: the times of its first and last disturbed step.

    :param time: ``(L,)`` record times, s.
    :param disturbance: ``(L, 4)`` windowed disturbance torques of the records
        (``info["windowed_disturbance"]``; the reset record's is ignored).
    :return: ``(start, end)`` in s, or None if no step had a non-zero disturbance.
    """
    time = np.asarray(time, dtype=np.float64)
    disturbed = np.flatnonzero(np.any(np.asarray(disturbance)[1:] != 0.0, axis=-1)) + 1
    if disturbed.size == 0:
        return None
    return float(time[disturbed[0]]), float(time[disturbed[-1]])


def _check_options(
    settle_time: float, disturbance_window: tuple[float, float] | None, torque_limit: float | None
) -> None:
    check_real(settle_time, "settle_time", at_least=0.0)
    if disturbance_window is not None:
        window = np.asarray(disturbance_window, dtype=np.float64)
        if window.shape != (2,) or not np.all(np.isfinite(window)) or window[0] > window[1]:
            raise ValueError(
                "disturbance_window must be (start, end) seconds with start <= end, "
                f"got {disturbance_window!r}"
            )
    if torque_limit is not None:
        check_real(torque_limit, "torque_limit", above=0.0)


def _safe_ratio(num: NDArray[np.float64], den: NDArray[np.float64]) -> NDArray[np.float64]:
    """``num / den``, NaN where ``den`` is 0."""
    out = np.full(num.shape, np.nan)
    np.divide(num, den, out=out, where=den > 0)
    return out


def _masked_rmse_max(
    errors: NDArray[np.float64], mask: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Row-wise RMS and maximum of ``errors`` where ``mask``; NaN for rows with an empty mask."""
    count = mask.sum(axis=1).astype(np.float64)
    rmse = np.sqrt(_safe_ratio(np.sum(np.where(mask, errors**2, 0.0), axis=1), count))
    peak = np.max(np.where(mask, errors, -np.inf), axis=1)
    peak[count == 0] = np.nan
    return rmse, peak


def _equal_length_metrics(
    arrays: Mapping[str, NDArray[Any]],
    terminated: NDArray[np.bool_],
    settle_time: float,
    disturbance_window: tuple[float, float] | None,
    torque_limit: float | None,
) -> dict[str, NDArray[np.float64]]:
    """The metrics of ``B`` episodes of ``L >= 2`` records each; arrays of shape ``(B, L, ...)``."""
    time = arrays["time"]
    torque = arrays["torque"][:, 1:]
    dt = np.diff(time, axis=1)
    error = position_errors(arrays["pose"], arrays["reference"])
    heading = heading_errors(arrays["pose"], arrays["reference"])
    if disturbance_window is None:
        disturbed = np.any(arrays["windowed_disturbance"] != 0.0, axis=-1)
        disturbed[:, 0] = False
        index = np.arange(time.shape[1])
        first = np.argmax(disturbed, axis=1)
        last = time.shape[1] - 1 - np.argmax(disturbed[:, ::-1], axis=1)
        in_window = (index >= first[:, None]) & (index <= last[:, None]) & disturbed.any(axis=1)[:, None]
    else:
        start, end = disturbance_window
        in_window = (time >= start - TIME_TOLERANCE) & (time <= end + TIME_TOLERANCE)
    dist_rmse, dist_max = _masked_rmse_max(error, in_window)
    settled_rmse, _ = _masked_rmse_max(error, time >= settle_time - TIME_TOLERANCE)
    saturated = arrays["saturated"][:, 1:]
    slip = arrays["wheel_slip"][:, 1:]
    if torque_limit is not None:
        saturated = saturated | (np.max(np.abs(torque), axis=2) >= torque_limit * (1.0 - 1e-12))
    if torque.shape[1] >= 2:
        chattering = np.mean(np.abs(np.diff(torque, axis=1)), axis=(1, 2))
    else:
        chattering = np.full(time.shape[0], np.nan)
    return {
        "position_rmse": np.sqrt(np.mean(error**2, axis=1)),
        "heading_rmse": np.sqrt(np.mean(heading**2, axis=1)),
        "max_position_error": np.max(error, axis=1),
        "iae": np.sum(0.5 * (error[:, 1:] + error[:, :-1]) * dt, axis=1),
        "disturbance_rmse": dist_rmse,
        "disturbance_max": dist_max,
        "settled_rmse": settled_rmse,
        "control_energy": np.sum(np.sum(torque**2, axis=2) * dt, axis=1),
        "peak_torque": np.max(np.abs(torque), axis=(1, 2)),
        "saturation_fraction": np.mean(saturated, axis=1, dtype=np.float64),
        "chattering": chattering,
        "mean_slip": np.mean(np.abs(slip), axis=(1, 2)),
        "sliding_fraction": np.mean(np.max(np.abs(slip), axis=2) > SLIDING_SPEED, axis=1, dtype=np.float64),
        "terminated": terminated.astype(np.float64),
        "duration": time[:, -1].astype(np.float64),
    }


def _check_arrays(arrays: Mapping[str, Any], batched: bool) -> dict[str, NDArray[Any]]:
    """The metric inputs as float64 (bool for ``saturated``) arrays of consistent shapes."""
    lead = 2 if batched else 1
    out: dict[str, NDArray[Any]] = {}
    for key in _METRIC_INPUTS:
        if key not in arrays:
            raise ValueError(f"episode records lack {key!r}; they need {list(_METRIC_INPUTS)}")
        value: NDArray[Any] = np.asarray(arrays[key], dtype=INFO_FIELDS[key].dtype)
        shape = RECORD_FIELDS[key]
        if value.ndim != lead + len(shape) or value.shape[lead:] != shape:
            expected = ("B", "L", *map(str, shape)) if batched else ("L", *map(str, shape))
            raise ValueError(f"records[{key!r}] must have shape ({', '.join(expected)}), got {value.shape}")
        if key != "saturated" and not np.all(np.isfinite(value)):
            raise ValueError(f"records[{key!r}] contains NaN or infinity")
        out[key] = value
    lengths = {value.shape[:lead] for value in out.values()}
    if len(lengths) != 1:
        raise ValueError(f"the record arrays disagree on the number of records: {sorted(lengths)}")
    return out


def batch_metrics(
    arrays: Mapping[str, ArrayLike],
    lengths: ArrayLike | None = None,
    terminated: ArrayLike | None = None,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
    disturbance_window: tuple[float, float] | None = None,
    torque_limit: float | None = None,
) -> dict[str, NDArray[np.float64]]:
    """The metrics of a batch of episodes, padded to a common number of records.

    :param arrays: ``time`` ``(B, L)``, ``pose`` and ``reference`` ``(B, L, 3)``, ``torque`` and
        ``windowed_disturbance`` ``(B, L, 4)``, ``saturated`` ``(B, L)``; entries past a row's length are
        ignored (they must be finite).
    :param lengths: ``(B,)`` number of records of each episode (default: all ``L``), each >= 2.
    :param terminated: ``(B,)`` whether each episode ended early (default: none).
    :param settle_time: see :func:`episode_metrics`.
    :param disturbance_window: see :func:`episode_metrics`.
    :param torque_limit: see :func:`episode_metrics`.
    :return: each metric of :data:`METRICS` as a ``(B,)`` array.
    :raises ValueError: missing or malformed arrays, bad lengths or options.
    """
    _check_options(settle_time, disturbance_window, torque_limit)
    data = _check_arrays(arrays, batched=True)
    batch, size = data["time"].shape
    lengths = np.full(batch, size) if lengths is None else np.asarray(lengths)
    if lengths.shape != (batch,) or not np.issubdtype(lengths.dtype, np.integer):
        raise ValueError(f"lengths must be {batch} whole numbers, got {lengths!r}")
    if np.any(lengths < 2) or np.any(lengths > size):
        raise ValueError(
            f"each length must be in [2, {size}] (the reset record and >= 1 step), got {lengths}"
        )
    ended = np.zeros(batch, dtype=bool) if terminated is None else np.asarray(terminated)
    if ended.shape != (batch,) or ended.dtype != bool:
        raise ValueError(f"terminated must be {batch} booleans, got {terminated!r}")
    out = {name: np.full(batch, np.nan) for name in METRICS}
    for length in np.unique(lengths):
        rows = np.flatnonzero(lengths == length)
        part = {key: value[rows, :length] for key, value in data.items()}
        if np.any(np.diff(part["time"], axis=1) <= 0.0):
            raise ValueError("record times must increase strictly within an episode")
        values = _equal_length_metrics(part, ended[rows], settle_time, disturbance_window, torque_limit)
        for name, value in values.items():
            out[name][rows] = value
    return out


def episode_metrics(
    records: Sequence[Mapping[str, Any]] | Mapping[str, ArrayLike] | EpisodeRecorder,
    *,
    settle_time: float = DEFAULT_SETTLE_TIME,
    disturbance_window: tuple[float, float] | None = None,
    torque_limit: float | None = None,
) -> dict[str, float]:
    """The metrics of one episode (see the module docstring for their definitions).

    :param records: the env's ``info`` dicts from ``reset`` and every step, or the same as arrays
        (``time`` ``(L,)``, ``pose`` ``(L, 3)``, ..., and optionally ``terminated``, a bool), or an
        :class:`EpisodeRecorder`. A list of dicts is terminated if its last one has a
        ``termination_reason``.
    :param settle_time: ``settled_rmse`` uses the records with ``t >= settle_time``, s.
    :param disturbance_window: ``(start, end)`` s; None infers it from the records.
    :param torque_limit: the env's torque limit, N m: steps with a torque at it count as
        saturated (None: only the steps the env flagged).
    :return: ``{metric: value}`` for every metric of :data:`METRICS`; NaN where undefined.
    :raises ValueError: missing or malformed records (fewer than two, times not increasing, NaN),
        or a bad option.
    """
    if isinstance(records, EpisodeRecorder):
        arrays: Mapping[str, Any] = records.arrays()
    elif isinstance(records, Mapping):
        arrays = records
    elif isinstance(records, Sequence) and all(isinstance(r, Mapping) for r in records):
        recorder = EpisodeRecorder()
        for info in records:
            recorder.add(info)
        arrays = recorder.arrays()
    else:
        raise ValueError("records must be a list of info dicts, a mapping of arrays or an EpisodeRecorder")
    data = _check_arrays(arrays, batched=False)
    terminated = arrays.get("terminated", False)
    if not isinstance(terminated, (bool, np.bool_)):
        raise ValueError(f"records['terminated'] must be a bool, got {terminated!r}")
    values = batch_metrics(
        {key: value[None] for key, value in data.items()},
        [data["time"].shape[0]],
        [bool(terminated)],
        settle_time=settle_time,
        disturbance_window=disturbance_window,
        torque_limit=torque_limit,
    )
    return {name: float(value[0]) for name, value in values.items()}


class EpisodeRecorder:
    """Collects the ``info`` dicts of one episode of a single env into arrays.

    Example::

        recorder = EpisodeRecorder()
        obs, info = env.reset(seed=0)
        recorder.add(info)
        while not recorder.ended:
            action, _ = policy.predict(obs[None])
            obs, reward, terminated, truncated, info = env.step(action[0])
            recorder.add(info, truncated=truncated)
        metrics = episode_metrics(recorder)
    """

    def __init__(self) -> None:
        self._values: dict[str, list[Any]] = {key: [] for key in RECORD_FIELDS}
        self.terminated = False
        self.truncated = False

    def __len__(self) -> int:
        return len(self._values["time"])

    @property
    def ended(self) -> bool:
        """Whether the episode has ended (terminated, or truncated as told to :meth:`add`)."""
        return self.terminated or self.truncated

    def add(self, info: Mapping[str, Any], truncated: bool = False) -> None:
        """Append one record (the reset info first, then each step's).

        :param info: the env's info dict; a ``termination_reason`` marks the episode terminated.
        :param truncated: the step's ``truncated`` flag.
        :raises ValueError: a missing entry, or a record after the end of the episode.
        """
        if self.ended:
            raise ValueError("the episode has ended; start a new EpisodeRecorder")
        missing = [key for key in RECORD_FIELDS if key not in info]
        if missing:
            raise ValueError(f"info lacks {missing}; is it a MecanumTrack-v0 info dict?")
        for key, values in self._values.items():
            values.append(np.array(info[key], dtype=INFO_FIELDS[key].dtype))
        self.terminated = "termination_reason" in info
        self.truncated = bool(truncated)

    def arrays(self) -> dict[str, Any]:
        """The records as arrays (``time`` ``(L,)``, ``pose`` ``(L, 3)``, ...) and ``terminated``."""
        out: dict[str, Any] = {
            key: np.array(values).reshape((len(values), *RECORD_FIELDS[key]))
            for key, values in self._values.items()
        }
        out["terminated"] = self.terminated
        return out


def _student_t_quantile(p: float, df: int) -> float:
    """The ``p`` quantile of Student's t distribution, from ``scipy.stats.t.ppf`` (imported here).

    :raises ImportError: scipy is not installed (the ``stats`` extra).
    """
    try:
        from scipy.stats import t
    except ImportError as error:
        raise ImportError(
            "the confidence intervals of aggregate_metrics need scipy: pip install 'mecanum-track[stats]'"
        ) from error
    return float(t.ppf(p, df))


def aggregate_metrics(
    episodes: Sequence[Mapping[str, float]],
    *,
    cvar_fraction: float = 0.1,
) -> dict[str, dict[str, float]]:
    """Mean, spread, confidence interval and worst case of each metric over episodes.

    NaN values (a metric undefined for an episode, e.g. no disturbance window) are left out, and
    ``n`` counts the others.

    :param episodes: one ``{metric: value}`` per episode, all with the same metrics.
    :param cvar_fraction: the worst case is the mean of the worst ``ceil(cvar_fraction * n)``
        episodes (worst: largest, or smallest for a metric of :data:`METRICS` whose
        ``higher_is_worse`` is False; metrics not in :data:`METRICS` count larger as worse).
    :return: ``{metric: {"mean", "std" (sample, ddof 1), "ci95" (half-width of the two-sided 95 %
        Student t interval of the mean), "cvar", "n"}}``; ``std`` and ``ci95`` are NaN below two
        values, everything but ``n`` is NaN without any value.
    :raises ValueError: no episodes, episodes with different metrics, or a bad option.
    :raises ImportError: two or more values of a metric and no scipy (the ``stats`` extra).
    """
    if len(episodes) == 0:
        raise ValueError("aggregate_metrics needs at least one episode")
    if not (0.0 < cvar_fraction <= 1.0):
        raise ValueError(f"cvar_fraction must be in (0, 1], got {cvar_fraction!r}")
    names = list(episodes[0])
    for i, episode in enumerate(episodes):
        if set(episode) != set(names):
            raise ValueError(f"episode {i} has metrics {sorted(episode)}, episode 0 has {sorted(names)}")
    out: dict[str, dict[str, float]] = {}
    for name in names:
        values = np.array([float(episode[name]) for episode in episodes])
        values = values[~np.isnan(values)]
        n = values.size
        stats = {"mean": math.nan, "std": math.nan, "ci95": math.nan, "cvar": math.nan, "n": float(n)}
        if n:
            higher_is_worse = METRICS[name].higher_is_worse if name in METRICS else True
            ordered = np.sort(values)
            worst = ordered[::-1] if higher_is_worse else ordered
            # Identical values (a deterministic scenario) have exactly their value as mean and 0 spread.
            stats["mean"] = float(values[0]) if ordered[0] == ordered[-1] else float(np.mean(values))
            stats["cvar"] = float(np.mean(worst[: max(1, math.ceil(cvar_fraction * n - 1e-9))]))
        if n >= 2:
            stats["std"] = 0.0 if ordered[0] == ordered[-1] else float(np.std(values, ddof=1))
            stats["ci95"] = _student_t_quantile(0.975, n - 1) * stats["std"] / math.sqrt(n)
        out[name] = stats
    return out
