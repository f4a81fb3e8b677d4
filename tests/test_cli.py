"""What the command lines share: the ``--out`` checks, scenario files, the one-line error, a missing
extra's message and help without reST markup."""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import re
import subprocess
import sys
import tempfile
import tomllib
from collections.abc import Callable
from pathlib import Path

import pytest

from baselines import CONTROLLERS
from mecanum_gym.scenarios import PRESETS
from train import cli
from train.evaluate import main as evaluate_main
from train.paper import main as paper_main
from train.train import main as train_main

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "train" / "configs"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
#: The console scripts of pyproject.toml: name -> "module:function".
SCRIPTS: dict[str, str] = PYPROJECT["project"]["scripts"]

COMMANDS: dict[str, tuple[Callable[[list[str]], int], list[str]]] = {
    "mecanum-eval": (evaluate_main, ["--policy", "pid", "--seeds", "0", "--duration", "0.2"]),
    "mecanum-paper": (paper_main, ["--duration", "0.2"]),
    "mecanum-train": (train_main, ["--config", str(CONFIGS / "sac.yaml"), "--no-progress-bar"]),
}


def read_only_folder(path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder files cannot be created in: by its mode, or, for root (whom modes do not stop), by
    making the creation of a file in it fail as the OS does for a read-only folder."""
    path.mkdir()
    path.chmod(0o555)
    try:
        with tempfile.TemporaryFile(dir=path):
            writable = True
    except OSError:
        writable = False
    if writable:
        create = tempfile.TemporaryFile

        def refuse(*args: object, dir: str | None = None, **kwargs: object) -> object:
            if dir is not None and Path(dir).resolve() == path.resolve():
                raise PermissionError(13, "Permission denied", dir)
            return create(*args, dir=dir, **kwargs)  # type: ignore[call-overload]

        monkeypatch.setattr(tempfile, "TemporaryFile", refuse)
    return path


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("case", ["existing file", "below a file", "read-only folder"])
def test_an_unusable_out_is_one_error_line_and_exit_2(
    command: str,
    case: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    main, args = COMMANDS[command]

    def computed(*args: object, **kwargs: object) -> None:
        raise AssertionError("computed before --out was checked")

    for module, name in (("evaluate", "evaluate_all"), ("paper", "evaluate_all"), ("train", "_learn")):
        monkeypatch.setattr(f"train.{module}.{name}", computed)
    if case == "existing file":
        out = tmp_path / "results"
        out.write_text("not a folder")
    elif case == "below a file":
        (tmp_path / "file").write_text("")
        out = tmp_path / "file" / "results"
    else:
        out = read_only_folder(tmp_path / "locked", monkeypatch)
    try:
        assert main([*args, "--out", str(out)]) == 2
    finally:
        if case == "read-only folder":
            (tmp_path / "locked").chmod(0o755)
    error = capsys.readouterr().err
    assert error.startswith(f"{command}: error: --out {out} ")
    assert error.count("\n") == 1
    assert list(out.iterdir()) == [] if case == "read-only folder" else not out.is_dir()


def test_prepare_output_creates_the_folder_and_its_parents(tmp_path: Path) -> None:
    out = cli.prepare_output(tmp_path / "a" / "b")
    assert out.is_dir() and not list(out.iterdir())
    assert cli.prepare_output(out) == out  # an existing folder is fine


def test_fail_prints_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.fail("prog", ValueError("first\nsecond")) == cli.ERROR_STATUS == 2
    assert capsys.readouterr().err == "prog: error: first second\n"


def test_a_scenario_file_is_validated_like_keyword_arguments(tmp_path: Path) -> None:
    good = tmp_path / "good.yaml"
    good.write_text(
        "base: paper\ntorque_limit: 50\ndisturbances: [{name: step, amplitude: 2.0, start: 1.0}]\n"
    )
    assert cli.scenario_spec(str(good)) == {
        "base": "paper",
        "torque_limit": 50,
        "disturbances": [{"name": "step", "amplitude": 2.0, "start": 1.0}],
    }
    assert cli.scenario_spec("randomized") == "randomized"
    for text, message in [
        ("base: paper\ntorque_limt: 50\n", "torque_limt"),
        ("base: moon\n", "unknown scenario 'moon'"),
        ("disturbances: [{name: sine, amplitud: 1}]\n", "amplitud"),
        ("[1, 2]\n", "must hold a mapping"),
        ("base: [paper\n", "not valid YAML"),
        ("!!python/object:os.system {}\n", "not valid YAML"),
    ]:
        bad = tmp_path / "bad.yaml"
        bad.write_text(text)
        with pytest.raises(ValueError, match=message):
            cli.scenario_spec(str(bad))
    with pytest.raises(ValueError, match="no such scenario file"):
        cli.scenario_spec(str(tmp_path / "missing.yml"))
    with pytest.raises(ValueError, match="neither a preset"):
        cli.scenario_spec("moon")


def test_mecanum_eval_runs_a_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "weak_motors.yaml"
    scenario.write_text("base: nominal\ntorque_limit: 5.0\nduration: 1.0\n")
    out = tmp_path / "eval"
    args = ["--policy", "pid", "--scenario", "nominal", str(scenario), "--seeds", "0", "--out", str(out)]
    assert evaluate_main([*args, "--duration", "1.0"]) == 0
    table = capsys.readouterr().out
    assert f"| pid | {scenario} | 1 |" in table
    rows = (out / "episodes.csv").read_text().splitlines()
    peaks = {row.split(",")[1]: row for row in rows[1:]}
    header = rows[0].split(",")
    peak = header.index("peak_torque")
    assert float(peaks[str(scenario)].split(",")[peak]) <= 5.0 < float(peaks["nominal"].split(",")[peak])


def test_mecanum_paper_takes_a_scenario_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scenario = tmp_path / "bad.yaml"
    scenario.write_text("base: paper\ntorque_limit: -1\n")
    out = tmp_path / "paper"
    assert paper_main(["--scenario", str(scenario), "--out", str(out)]) == 2
    assert "torque_limit" in capsys.readouterr().err and not out.exists()
    assert paper_main(["--scenario", "paper", "nominal", "--out", str(out)]) == 2
    assert "one --scenario" in capsys.readouterr().err


@pytest.mark.skipif(os.name != "posix", reason="modes are POSIX")
def test_read_only_folder_helper_really_refuses(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    folder = read_only_folder(tmp_path / "locked", monkeypatch)
    with pytest.raises(ValueError, match="cannot be created or written"):
        cli.prepare_output(folder)
    folder.chmod(0o755)


def help_of(command: str, capsys: pytest.CaptureFixture[str]) -> str:
    module, function = SCRIPTS[command].split(":")
    main = getattr(importlib.import_module(module), function)
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", sorted(SCRIPTS))
def test_no_help_shows_rest_markup(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    text = help_of(command, capsys)
    assert f"usage: {command}" in text
    for markup in ("``", ":func:", ":class:", ":mod:", ":data:", ":meth:", ":param", "::"):
        assert markup not in text, f"{command} --help shows {markup!r}"
    assert not re.search(r":\w+:`", text), f"{command} --help shows a reST role"
    assert not [line for line in text.splitlines() if line.lstrip().startswith("`")]


def test_plain_text_drops_inline_markup() -> None:
    text = (
        "``mecanum-tune``: see :func:`~mecanum_gym.evaluation.evaluate`, :mod:`baselines`, "
        ":ref:`the guide <guide>` and **this**, *that*; 2*3*4 stays"
    )
    assert (
        cli.plain_text(text) == "mecanum-tune: see evaluate, baselines, the guide and this, that; 2*3*4 stays"
    )
    assert cli.summary("\n``a``: first\n    line.\n\nSecond paragraph.\n") == "a: first line."


def test_eval_help_explains_the_policy_forms_and_lists_the_presets(
    capsys: pytest.CaptureFixture[str],
) -> None:
    text = help_of("mecanum-eval", capsys)
    for form in ("C:FILE.yaml", "C:tuned", "best:SCENARIO", "MODEL.zip", *CONTROLLERS):
        assert form in text
    assert re.search(r"^  C  +controller family", text, re.MULTILINE)
    assert re.search(r"^  best  +the best of family of the scenario evaluated", text, re.MULTILINE)
    for name in PRESETS:
        assert re.search(rf"\b{re.escape(name)}\b", text), f"preset {name} is not in mecanum-eval --help"


def requirements(extra: str) -> set[str]:
    """The normalised names of the distributions an extra of pyproject.toml installs, nested extras too."""
    names: set[str] = set()
    for requirement in PYPROJECT["project"]["optional-dependencies"][extra]:
        match = re.match(r"([\w.-]+)(?:\[([^]]*)\])?", requirement)
        assert match is not None
        if match.group(1) == "mecanum-track":
            for included in match.group(2).split(","):
                names |= requirements(included)
        else:
            names.add(re.sub(r"[-_.]+", "-", match.group(1)).lower())
    return names


def test_the_modules_of_each_extra_come_with_it() -> None:
    distributions = importlib.metadata.packages_distributions()
    for extra, modules in cli.EXTRA_MODULES.items():
        installed = requirements(extra)
        for module in modules:
            names = {re.sub(r"[-_.]+", "-", name).lower() for name in distributions[module.split(".")[0]]}
            assert names & installed, f"{module} of {extra!r} is not installed by the extra"


#: Runs a console script as its entry point does, with the packages of argv[1] (comma-separated) not
#: found, as if they were not installed. (A ``None`` in sys.modules would also stop their import, but
#: scipy takes a "torch" entry there for torch itself.)
WITHOUT = """
import importlib, sys

class NotInstalled:
    missing = sys.argv[1].split(",")

    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if name.split(".")[0] in cls.missing:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None

sys.meta_path.insert(0, NotInstalled)
module, function = sys.argv[2].split(":")
sys.argv = sys.argv[3:]
sys.exit(getattr(importlib.import_module(module), function)())
"""


def run_without(modules: str, command: str, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", WITHOUT, modules, SCRIPTS[command], command, *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )


@pytest.mark.parametrize(
    ("command", "missing", "args", "extra"),
    [
        ("mecanum-tune", "ray", ["--scenario", "paper"], "sweep"),
        ("mecanum-tune", "optuna", ["--scenario", "paper"], "sweep"),
        ("mecanum-sweep", "ray", ["--config", "{CONFIG}"], "sweep"),
        ("mecanum-sweep", "rliable", ["--config", "{CONFIG}"], "sweep"),
        ("mecanum-sweep", "torch,yaml", ["--config", "{CONFIG}", "--rescore"], "sweep"),
        ("mecanum-train", "torch", ["--config", "{CONFIG}"], "rl"),
        ("mecanum-train", "stable_baselines3", ["--config", "{CONFIG}"], "rl"),
        ("mecanum-train", "yaml", ["--config", "{CONFIG}"], "rl"),
        ("mecanum-eval", "scipy", ["--policy", "pid"], "stats"),
        ("mecanum-eval", "torch", ["--policy", "pid", "{MODEL}"], "rl"),
        ("mecanum-eval", "yaml", ["--policy", "nnasmc:{OPTIONS}"], "rl"),
        ("mecanum-eval", "yaml", ["--policy", "nnasmc:tuned"], "rl"),
        ("mecanum-eval", "yaml", ["--policy", "pid", "--scenario", "{SCENARIO}"], "rl"),
        ("mecanum-paper", "matplotlib", [], "plots"),
        ("mecanum-pareto", "matplotlib", ["--scenario", "paper"], "plots"),
    ],
)
def test_a_missing_extra_is_one_error_line_naming_it(
    command: str, missing: str, args: list[str], extra: str, tmp_path: Path
) -> None:
    (tmp_path / "model.zip").write_bytes(b"not read")
    files = {
        "CONFIG": str(CONFIGS / ("sweeps/residual_seeds.yaml" if command == "mecanum-sweep" else "sac.yaml")),
        "MODEL": str(tmp_path / "model.zip"),
        "OPTIONS": str(CONFIGS / "tuned" / "nnasmc_paper.yaml"),
        "SCENARIO": str(CONFIGS / "scenarios" / "randomized_s2r_no_latency.yaml"),
    }
    result = run_without(
        missing, command, *[arg.format(**files) for arg in args], "--out", str(tmp_path / "out")
    )
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.count("\n") == 1, result.stderr
    assert result.stderr.startswith(f"{command}: error: ")
    assert f'needs the "{extra}" extra' in result.stderr
    assert result.stderr.rstrip().endswith(f'pip install "mecanum-track[{extra}]"')
    assert not (tmp_path / "out").exists()


def test_rescoring_a_sweep_does_not_need_ray(tmp_path: Path) -> None:
    config = str(CONFIGS / "sweeps" / "residual_seeds.yaml")
    result = run_without(
        "ray,optuna", "mecanum-sweep", "--config", config, "--out", str(tmp_path), "--rescore"
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    expected = f"no finished sweep to score again in {tmp_path.resolve()} (no summary.json)"
    assert result.stderr == f"mecanum-sweep: error: {expected}\n"
