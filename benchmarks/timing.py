"""What every benchmark shares: repeated timings and their summary, subprocess runs, printing.

Standard library only, so that a subprocess measuring import or start-up time loads nothing else
before it starts its clock.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
_RESULT_PREFIX = "BENCHMARK-RESULT "

# A subprocess imports a module of this package, calls one of its functions with JSON keyword
# arguments and prints the JSON result on a marked line.
_CHILD = f"""
import importlib, json, sys
sys.path.insert(0, {str(ROOT)!r})
module = importlib.import_module("benchmarks." + sys.argv[1])
result = getattr(module, sys.argv[2])(**json.loads(sys.argv[3]))
print({_RESULT_PREFIX!r} + json.dumps(result), flush=True)
"""


@dataclass(frozen=True)
class Sample:
    """Repeated measurements of one quantity.

    :param values: one value per repetition.
    """

    values: tuple[float, ...]

    def __post_init__(self) -> None:
        if not self.values:
            raise ValueError("a sample needs at least one value")

    @property
    def median(self) -> float:
        return statistics.median(self.values)

    @property
    def low(self) -> float:
        return min(self.values)

    @property
    def high(self) -> float:
        return max(self.values)

    def format(self, unit: str = "", digits: int = 3, prefixes: bool = True) -> str:
        """``median unit (min-max, n reps)``, with SI prefixes unless ``prefixes`` is false."""
        show = (lambda v: si(v, digits)) if prefixes else (lambda v: f"{v:.{digits}g}")
        return f"{show(self.median)}{unit} ({show(self.low)}-{show(self.high)}, {len(self.values)} reps)"


def si(value: float, digits: int = 3) -> str:
    """``value`` with ``digits`` significant digits and a k/M/G suffix (or m/u for small values)."""
    magnitude = abs(value)
    for factor, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m"), (1e-6, "u")):
        if magnitude >= factor:
            return f"{value / factor:.{digits}g}{suffix}"
    return f"{value:.{digits}g}"


def interleaved(runs: Sequence[Callable[[], float]], repeats: int) -> list[Sample]:
    """Call each of ``runs`` in turn, ``repeats`` rounds; one sample per run.

    Each call returns its own measurement. Alternating the runs spreads a change of the machine's
    load over all of them, which keeps their ratios fair.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    values: list[list[float]] = [[] for _ in runs]
    for _ in range(repeats):
        for run, out in zip(runs, values, strict=True):
            out.append(run())
    return [Sample(tuple(v)) for v in values]


def calibrate(step: Callable[[int], float], seconds: float, minimum: int = 3) -> int:
    """How many steps take about ``seconds``, after a first, untimed step (which may compile).

    :param step: ``step(count)`` runs ``count`` steps and returns the time they took, s.
    :param seconds: the wanted duration of one repetition.
    :param minimum: the fewest steps to return.
    """
    step(1)
    count = 1
    while True:
        elapsed = step(count)
        if elapsed >= 0.2 * seconds or count >= 1 << 24:
            return max(minimum, round(count * seconds / max(elapsed, 1e-9)))
        count *= 4


def run_child(
    module: str, function: str, kwargs: Mapping[str, Any] | None = None, env: Mapping[str, str] | None = None
) -> Any:
    """Run ``benchmarks.module.function(**kwargs)`` in a fresh Python process; its result.

    :param env: variables added to (or, if empty strings, removed from) the inherited environment.
    :raises RuntimeError: the subprocess failed or printed no result.
    """
    child_env = dict(os.environ)
    for key, value in (env or {}).items():
        if value:
            child_env[key] = value
        else:
            child_env.pop(key, None)
    # Linux carries a process's peak RSS (ru_maxrss) over fork and exec: a child started from this
    # process would report at least this process's size. A shell in between, which forks before it
    # runs Python (the command is not its last), hands on only its own small peak.
    command = [sys.executable, "-c", _CHILD, module, function, json.dumps(dict(kwargs or {}))]
    done = subprocess.run(
        ["/bin/sh", "-c", '"$0" "$@"; exit $?', *command],
        capture_output=True,
        text=True,
        env=child_env,
        check=False,
    )
    for line in reversed(done.stdout.splitlines()):
        if line.startswith(_RESULT_PREFIX):
            return json.loads(line[len(_RESULT_PREFIX) :])
    raise RuntimeError(
        f"benchmark subprocess {module}.{function} failed (exit {done.returncode}):\n{done.stderr[-3000:]}"
    )


def _children_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(run: Callable[[], Any]) -> float:
    """Seconds that ``run()`` takes."""
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


@dataclass
class Report:
    """Figures printed as they come, and the targets checked at the end.

    :param machine: the CPU the figures come from, printed with each section's title and each target.
    :param checks: ``(target, measured, met)`` of every target measured so far.
    """

    machine: str = ""
    checks: list[tuple[str, str, bool]] = field(default_factory=list)

    @contextmanager
    def section(self, title: str) -> Iterator[None]:
        """Print the title; at the end, the wall and CPU time the section took and the load.

        A single-threaded loop that got less CPU time than wall time shared the cores with other
        work, and its rates are low by about that share.
        """
        print(f"\n## {title}" + (f" [{self.machine}]" if self.machine else ""), flush=True)
        wall, own, children = time.perf_counter(), time.process_time(), _children_cpu_seconds()
        yield
        self.line(
            "section took",
            f"{time.perf_counter() - wall:.1f} s wall; CPU {time.process_time() - own:.1f} s here, "
            f"{_children_cpu_seconds() - children:.1f} s in subprocesses; load {os.getloadavg()[0]:.2f}",
        )

    @staticmethod
    def line(label: str, text: str) -> None:
        print(f"  {label:<58} {text}", flush=True)

    def check(self, target: str, measured: str, met: bool) -> None:
        """Record (and print) whether a target is met."""
        self.checks.append((target, measured, met))
        self.line(f"target: {target}", f"{'MET' if met else 'MISSED'} ({measured}{self._on()})")

    def _on(self) -> str:
        return f" on {self.machine}" if self.machine else ""

    def summary(self, pending: Sequence[str]) -> None:
        """Print every target checked, and those not measured in this run."""
        print("\n## Targets", flush=True)
        for target, measured, met in self.checks:
            self.line(target, f"{'MET   ' if met else 'MISSED'} {measured}{self._on()}")
        for target in pending:
            self.line(target, "not measured in this run")
