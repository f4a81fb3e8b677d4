"""What the command lines share: env options, scenario files, the output directory and the error path.

Every command reports bad input the same way: one line ``PROG: error: MESSAGE`` on stderr and exit
status 2, before anything is computed or created where it can be checked first. A missing extra
of the package is reported so too (:func:`require_extra`): the command modules import the
extras' packages only when they run, so that ``--help`` and this line work without them.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gymnasium.error import DependencyNotInstalled

from mecanum_gym.metrics import DEFAULT_SETTLE_TIME
from mecanum_gym.scenarios import PRESETS, make_scenario

__all__ = [
    "ERROR_STATUS",
    "EXTRA_MODULES",
    "MissingExtra",
    "add_env_options",
    "env_arguments",
    "fail",
    "load_scenario_file",
    "plain_text",
    "prepare_output",
    "require_extra",
    "scenario_spec",
    "summary",
]

#: The exit status of a command given bad input (argparse's).
ERROR_STATUS = 2

#: The modules the commands import from each extra of the package (``pyproject.toml``), with
#: those of the extras it includes.
EXTRA_MODULES: dict[str, tuple[str, ...]] = {
    "stats": ("scipy.stats",),
    "plots": ("matplotlib", "scipy.stats"),
    "rl": ("torch", "stable_baselines3", "tensorboard", "tqdm", "rich", "yaml", "scipy.stats"),
    "sweep": (
        "ray.tune", "optuna", "rliable.metrics",
        "torch", "stable_baselines3", "tensorboard", "tqdm", "rich", "yaml", "scipy.stats",
    ),
}  # fmt: skip


class MissingExtra(DependencyNotInstalled):
    """An extra of the package that something needs is not installed; the message says how to install it."""


def require_extra(extra: str, what: str, modules: Sequence[str] | None = None) -> None:
    """Check that the modules ``what`` needs from the extra ``extra`` import.

    :param extra: an extra of the package, a key of :data:`EXTRA_MODULES`.
    :param what: what needs them, the start of the message (``"mecanum-tune"``, ``"loading m.zip"``).
    :param modules: the modules to import (default: all of the extra's).
    :raises MissingExtra: one of them does not import; the message names the extra and its install
        command, e.g. ``mecanum-tune needs the "sweep" extra (No module named 'ray'): pip install
        "mecanum-track[sweep]"``.
    """
    for module in EXTRA_MODULES[extra] if modules is None else modules:
        try:
            importlib.import_module(module)
        except ImportError as error:
            raise MissingExtra(
                f'{what} needs the "{extra}" extra ({error}): pip install "mecanum-track[{extra}]"'
            ) from error


_ROLE = re.compile(r":[\w:.-]+:`(~?)([^`<]*?)(?:\s*<[^`>]*>)?`")
_LITERAL = re.compile(r"``(.+?)``")
_EMPHASIS = re.compile(r"(?<![\w*])(\*{1,2})(?=\S)(.+?)(?<=\S)\1(?![\w*])")


def plain_text(text: str) -> str:
    """``text`` without reST inline markup, for the help of a command line.

    A role (``:func:`a.b```) becomes its target (``a.b``; ``b`` after ``~``, the title of
    ``:ref:`title <target>```), a literal between double backquotes and ``*emphasis*`` or
    ``**strong**`` lose their marks, and any backquote left over is dropped.
    """

    def role(match: re.Match[str]) -> str:
        tilde, target = match.groups()
        return target.rsplit(".", 1)[-1] if tilde else target

    text = _ROLE.sub(role, text)
    text = _LITERAL.sub(r"\1", text)
    text = _EMPHASIS.sub(r"\2", text)
    return text.replace("`", "")


def summary(doc: str | None) -> str:
    """The first paragraph of a docstring on one line, as plain text (:func:`plain_text`)."""
    paragraph = (doc or "").strip().split("\n\n", 1)[0]
    return plain_text(" ".join(paragraph.split()))


def fail(prog: str, error: BaseException | str) -> int:
    """Print ``PROG: error: MESSAGE`` on one line of stderr; returns :data:`ERROR_STATUS`."""
    message = " ".join(str(error).split())
    print(f"{prog}: error: {message}", file=sys.stderr)
    return ERROR_STATUS


def prepare_output(out: str | Path, option: str = "--out") -> Path:
    """Create the directory ``out`` (and its parents) and check that files can be written in it.

    :raises ValueError: ``out`` is an existing file, cannot be created, or is not writable.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"{option} {out} is an existing file, not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as error:
        reason = error.strerror or str(error)
        raise ValueError(f"{option} {out} cannot be created or written: {reason}") from error
    return out


def load_scenario_file(path: str | Path) -> dict[str, Any]:
    """The scenario of a YAML file, read with ``yaml.safe_load`` and validated as keyword arguments are.

    The file holds a mapping as :func:`mecanum_gym.scenarios.make_scenario` takes it, e.g.
    ``{"base": "paper", "torque_limit": 50, "disturbances": [...]}``.

    :returns: the mapping, checked by building the scenario.
    :raises ValueError: no such file, YAML that does not parse, or not a valid scenario.
    :raises MissingExtra: PyYAML (of the ``rl`` extra) is not installed.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such scenario file: {path}")
    require_extra("rl", f"reading {path}", ["yaml"])
    import yaml

    try:
        values = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ValueError(f"{path} is not valid YAML: {error}") from error
    if not isinstance(values, dict):
        raise ValueError(f"{path} must hold a mapping of scenario fields, got {values!r}")
    try:
        make_scenario(values)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error
    return values


def scenario_spec(spec: str, relative_to: str | Path | None = None) -> str | dict[str, Any]:
    """A preset name as is, or the scenario of a YAML file (``.yaml`` or ``.yml``).

    :param spec: a preset name of :data:`mecanum_gym.scenarios.PRESETS` or a file path.
    :param relative_to: the directory a relative file path starts from (default: the working one).
    :raises ValueError: neither a preset nor a readable scenario file.
    :raises MissingExtra: a file, without PyYAML.
    """
    if spec in PRESETS:
        return spec
    if Path(spec).suffix in (".yaml", ".yml"):
        path = Path(spec) if relative_to is None else Path(relative_to) / spec
        return load_scenario_file(path)
    raise ValueError(f"unknown scenario {spec!r}: neither a preset ({', '.join(PRESETS)}) nor a .yaml file")


def env_arguments(control_period: float | None, duration: float | None) -> dict[str, Any]:
    """The env arguments of the command line options that were given."""
    kwargs: dict[str, Any] = {}
    if control_period is not None:
        kwargs["control_period"] = control_period
    if duration is not None:
        kwargs["duration"] = duration
    return kwargs


def add_env_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--control-period``, ``--duration`` and ``--settle-time`` to ``parser``."""
    parser.add_argument("--control-period", type=float, default=None, help="s between actions (default 0.01)")
    parser.add_argument(
        "--duration", type=float, default=None, help="episode length, s (default: the scenario's)"
    )
    parser.add_argument(
        "--settle-time",
        type=float,
        default=DEFAULT_SETTLE_TIME,
        help=f"settled_rmse leaves out t < this, s (default {DEFAULT_SETTLE_TIME:g})",
    )
