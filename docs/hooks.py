"""The docs site's generated content, made from the code at build time (a mkdocs hook).

A page asks for a table with a marker on a line of its own, ``<!-- generated: NAME [ARG] -->``;
:func:`on_page_markdown` replaces it with what :data:`GENERATORS` makes of it. An unknown name
fails the build. This file and the API reference pages are the only places of the docs that name
the modules the objects live in.
"""

from __future__ import annotations

import argparse
import importlib
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]

#: The command-line tools, in the order of the reference: (command, module with ``build_parser``).
COMMANDS: tuple[tuple[str, str], ...] = (
    ("mecanum-eval", "train.evaluate"),
    ("mecanum-paper", "train.paper"),
    ("mecanum-train", "train.train"),
    ("mecanum-tune", "train.tune"),
    ("mecanum-sweep", "train.sweep"),
    ("mecanum-pareto", "train.pareto"),
    ("mecanum-curves", "train.curves"),
    ("mecanum-tuning-report", "train.tuning_report"),
    ("mecanum-slip", "train.slip"),
    ("mecanum-benchmarks", "benchmarks.run_all"),
    ("mecanum-benchmarks-traction", "benchmarks.traction"),
)

#: The figures of ``benchmarks/results`` that the results pages show, served beside the pages.
FIGURE_DIRS = ("benchmarks/results",)

MARKER = re.compile(r"^<!-- generated: ([\w-]+)(?: ([\w.-]+))? -->$", re.M)


ROLE = re.compile(r":\w+:`~?([\w.]+)`")


def _markdown(text: str) -> str:
    """Docstring text as Markdown: Sphinx roles as code, double backticks as single ones."""
    text = ROLE.sub(lambda m: f"`{m.group(1).rsplit('.', 1)[-1]}`", text)
    return text.replace("``", "`")


def _cell(text: str) -> str:
    """A table cell: pipes outside code spans escaped (inside one they are literal)."""
    parts = _markdown(text).split("`")
    return "`".join(part if i % 2 else part.replace("|", "\\|") for i, part in enumerate(parts))


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(_cell(c) for c in cells) + " |"


def _table(header: list[str], rows: list[list[str]]) -> str:
    return "\n".join([_row(header), _row(["---"] * len(header)), *(_row(r) for r in rows)])


def _bound(value: float, error_bound: float) -> str:
    from mecanum_gym.envs.observation import FLOAT32_MAX

    magnitude = abs(float(value))
    sign = "-" if value < 0 else ""
    if magnitude == np.float32(error_bound):
        return f"{sign}error_bound"
    if magnitude == np.float32(math.pi):
        return f"{sign}pi"
    if magnitude == np.float32(FLOAT32_MAX):
        return f"{sign}f32max"
    return f"{float(value):g}"


def observation_table(_: str | None = None) -> str:
    """The observation's entries, their meaning, unit and bounds (``error_bound`` symbolic)."""
    from mecanum_gym.envs.observation import OBSERVATION_ENTRIES, observation_space

    error_bound = 2.5  # any value; the bounds equal to it are written as the name
    space = observation_space(error_bound)
    rows = [
        [str(i), f"`{name}`", entry.meaning, entry.unit, _bound(low, error_bound), _bound(high, error_bound)]
        for i, ((name, entry), low, high) in enumerate(
            zip(OBSERVATION_ENTRIES.items(), space.low, space.high, strict=True)
        )
    ]
    return _table(["index", "name", "meaning", "unit", "low", "high"], rows)


def info_table(_: str | None = None) -> str:
    """The keys of ``info``: shape per robot, dtype, unit, meaning."""
    from mecanum_gym.envs.info import INFO_FIELDS

    rows = [
        [f"`{key}`", str(field.shape), np.dtype(field.dtype).name, field.unit, field.description]
        for key, field in INFO_FIELDS.items()
    ]
    return _table(["key", "shape", "dtype", "unit", "meaning"], rows)


def env_arguments_table(_: str | None = None) -> str:
    """The env's own arguments and those of its simulation config, with their defaults."""
    import inspect
    from dataclasses import fields

    from mecanum_gym.envs.env import MecanumTrackEnv
    from mecanum_gym.envs.simulator import SimulationConfig

    signature = inspect.signature(MecanumTrackEnv.__init__).parameters
    rows = [[f"`{n}`", f"`{p.default!r}`"] for n, p in signature.items() if p.default is not p.empty]
    rows += [[f"`{f.name}`", f"`{f.default!r}`"] for f in fields(SimulationConfig)]
    return _table(["argument", "default"], rows)


#: The data classes whose fields a page lists, by the key of the ``fields`` marker.
DATA_CLASSES: dict[str, tuple[str, str]] = {
    "scenario": ("mecanum_gym.scenario.scenarios", "Scenario"),
    "robot": ("mecanum_gym.scenario.robot", "RobotParams"),
    "uncertainty": ("mecanum_gym.scenario.uncertainty", "ParameterUncertainty"),
    "sensor_noise": ("mecanum_gym.scenario.sensors", "SensorNoise"),
    "actuator": ("mecanum_gym.scenario.actuator", "Actuator"),
    "sensors": ("mecanum_gym.scenario.sensors", "Sensors"),
    "traction": ("mecanum_gym.scenario.traction", "Traction"),
    "train-config": ("train.train", "TrainConfig"),
    "train-evaluation": ("train.train", "EvaluationConfig"),
    "train-checkpoint": ("train.train", "CheckpointConfig"),
    "train-mixture": ("train.train", "MixtureGroup"),
    "residual": ("agents.residual", "ResidualSpec"),
    "training-reward": ("agents.training_reward", "TrackingReward"),
    "sweep": ("train.sweep", "SweepConfig"),
}

#: The registries of named parts, by the key of the ``kinds`` marker.
REGISTRIES: dict[str, tuple[str, str]] = {
    "trajectories": ("mecanum_gym.scenario.trajectories", "TRAJECTORIES"),
    "disturbances": ("mecanum_gym.scenario.disturbances", "DISTURBANCES"),
}

PARAM = re.compile(r"^\s*:param (\w+):(.*(?:\n(?!\s*:(?:param|raises|returns?|r?type)\b)\s+\S.*)*)", re.M)


def _params(cls: type) -> dict[str, str]:
    """``name -> text`` of the ``:param name:`` lines of a class docstring, joined to one line."""
    return {m.group(1): " ".join(m.group(2).split()) for m in PARAM.finditer(cls.__doc__ or "")}


def _default_of(field: Any) -> str:
    from dataclasses import MISSING

    if field.default is not MISSING:
        return f"`{field.default!r}`"
    if field.default_factory is not MISSING:
        value = field.default_factory()
        return f"`{value.name}`" if hasattr(value, "name") else "its own table"
    return "required"


def fields_table(key: str | None) -> str:
    """The fields of a data class, their defaults and its docstring's words on each."""
    from dataclasses import fields

    module, name = DATA_CLASSES[str(key)]
    cls = getattr(importlib.import_module(module), name)
    params = _params(cls)
    rows = [
        [f"`{f.name}`", _default_of(f), params.get(f.name, "")]
        for f in fields(cls)
        if not f.name.startswith("_")
    ]
    return _table(["field", "default", "meaning"], rows)


def kinds_table(key: str | None) -> str:
    """The named kinds of a registry: name, their fields with defaults, the docstring's first line."""
    from dataclasses import fields

    module, name = REGISTRIES[str(key)]
    registry = getattr(importlib.import_module(module), name)
    rows = []
    for kind, cls in registry.items():
        parameters = ", ".join(f"`{f.name}={f.default!r}`" for f in fields(cls))
        rows.append([f"`{kind}`", (cls.__doc__ or "").strip().split("\n")[0], parameters])
    return _table(["name", "what it is", "fields and defaults"], rows)


def _effects(scenario: Any) -> str:
    from dataclasses import fields

    on = []
    for group in ("actuator", "sensors"):
        value = getattr(scenario, group)
        default = type(value)()
        on += [
            f"`{group}.{f.name}`" for f in fields(value) if getattr(value, f.name) != getattr(default, f.name)
        ]
    return ", ".join(on) or "none"


def presets_table(_: str | None = None) -> str:
    """The named presets with their description and main settings."""
    from mecanum_gym.scenario.presets import PRESETS

    rows = [
        [
            f"`{name}`",
            s.description,
            f"`{s.trajectory.name}`",
            f"{s.torque_limit:g}",
            f"{s.duration:g}",
            f"`{s.body_model}`",
            _effects(s),
        ]
        for name, s in PRESETS.items()
    ]
    return _table(
        [
            "preset",
            "what it is",
            "trajectory",
            "torque limit [N m]",
            "duration [s]",
            "body",
            "real-robot effects",
        ],
        rows,
    )


def preset_yaml(name: str | None) -> str:
    """A preset as the YAML mapping a scenario file would hold."""
    from mecanum_gym.scenario.presets import PRESETS

    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}")
    text = yaml.safe_dump(PRESETS[name].to_dict(), sort_keys=False, default_flow_style=None, width=100)
    return f"```yaml\n{text}```"


def metrics_table(_: str | None = None) -> str:
    """The metrics of an episode, with their unit."""
    from mecanum_gym.evaluation.metrics import METRICS

    rows = [[f"`{name}`", metric.unit, metric.description] for name, metric in METRICS.items()]
    return _table(["metric", "unit", "what it is"], rows)


def _value(value: Any) -> str:
    if isinstance(value, tuple) and value and all(v == value[0] for v in value):
        return f"`{value[0]!r}` (each of {len(value)})"
    return f"`{value!r}`"


def options_table(controller: str | None) -> str:
    """A scripted controller's options and their effective defaults."""
    import baselines

    options = baselines.check_options(str(controller), {})
    return _table(["option", "default"], [[f"`{k}`", _value(v)] for k, v in options.items()])


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:
        return f"`{action.dest}`"
    names = ", ".join(f"`{s}`" for s in action.option_strings)
    if action.nargs == 0:
        return names
    metavar = action.metavar or action.dest.upper()
    return f"{names} `{metavar}{' ...' if action.nargs in ('+', '*') else ''}`"


def _default(action: argparse.Action) -> str:
    if action.required:
        return "required"
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS):
        return ""
    value = action.default
    if isinstance(value, list):
        return "`" + " ".join(map(str, value)) + "`"
    return f"`{value}`"


def parser_of(module: str) -> argparse.ArgumentParser:
    """The parser of a command-line module (its ``build_parser()``)."""
    return importlib.import_module(module).build_parser()


def cli_reference(_: str | None = None) -> str:
    """Every command-line tool: usage, description and a table of its arguments."""
    sections = []
    for command, module in COMMANDS:
        parser = parser_of(module)
        rows = [
            [_flags(a), _default(a), a.help or ""]
            for a in parser._actions
            if not isinstance(a, argparse._HelpAction)
        ]
        usage = parser.format_usage().strip().removeprefix("usage: ")
        description = (parser.description or "").strip().split("\n\n")[0].replace("\n", " ")
        epilog = f"\n\n```text\n{parser.epilog.rstrip()}\n```" if parser.epilog else ""
        sections.append(
            f"## `{command}`\n\n{description}\n\n```text\n{usage}\n```\n\n"
            + _table(["argument", "default", "meaning"], rows)
            + epilog
        )
    return "\n\n".join(sections)


def commands_table(_: str | None = None) -> str:
    """One line a command: name and description."""
    rows = []
    for command, module in COMMANDS:
        parser = parser_of(module)
        description = (parser.description or "").strip().split("\n")[0]
        rows.append([f"`{command}`", description])
    return _table(["command", "what it does"], rows)


GENERATORS: dict[str, Callable[[str | None], str]] = {
    "observation": observation_table,
    "info": info_table,
    "env-arguments": env_arguments_table,
    "fields": fields_table,
    "kinds": kinds_table,
    "presets": presets_table,
    "preset-yaml": preset_yaml,
    "metrics": metrics_table,
    "options": options_table,
    "cli": cli_reference,
    "commands": commands_table,
}


def render(markdown: str) -> str:
    """The markdown with every marker replaced by its generated content.

    :raises ValueError: an unknown generator.
    """

    def replace(match: re.Match[str]) -> str:
        name, arg = match.group(1), match.group(2)
        if name not in GENERATORS:
            raise ValueError(f"unknown generated content {name!r}; known: {sorted(GENERATORS)}")
        return GENERATORS[name](arg)

    return MARKER.sub(replace, markdown)


# mkdocs hooks ------------------------------------------------------------------------------------


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Fill the page's markers."""
    return render(markdown)


HTML_ROLE = re.compile(r":(?:mod|class|func|data|meth|attr|exc|obj):<code>(~[\w.]*\.)?")


def on_page_content(html: str, page: Any, config: Any, files: Any) -> str:
    """Drop the Sphinx roles of the docstrings, as Sphinx shows them (``~a.B`` as ``B``)."""
    return HTML_ROLE.sub("<code>", html)


def on_files(files: Any, config: Any) -> Any:
    """Serve the figures of ``benchmarks/results`` at their paths in the repository."""
    from mkdocs.structure.files import File

    for folder in FIGURE_DIRS:
        for path in sorted((ROOT / folder).rglob("*.png")):
            uri = path.relative_to(ROOT).as_posix()
            files.append(File(uri, str(ROOT), config["site_dir"], config["use_directory_urls"]))
    return files
