"""The project's own rules: public objects are documented, the packages keep their layers.

The checks of the repository's state (ruff, the README against CI, the shipped configs) are
``.ci/run``'s lint steps, not tests.
"""

import ast
import importlib
import inspect
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ["mecanum_gym", "baselines", "agents", "train"]


def public_modules() -> list[str]:
    names = []
    for package in PACKAGES:
        module = importlib.import_module(package)
        names.append(package)
        for info in pkgutil.walk_packages(module.__path__, prefix=f"{package}."):
            if not info.name.rsplit(".", 1)[-1].startswith("_"):
                names.append(info.name)
    return names


@pytest.mark.parametrize("module_name", public_modules())
def test_every_public_function_and_class_is_documented(module_name: str) -> None:
    module = importlib.import_module(module_name)
    assert module.__doc__ and module.__doc__.strip(), f"{module_name} has no docstring"
    undocumented = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module_name:
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj):
            if not (obj.__doc__ and obj.__doc__.strip()):
                undocumented.append(name)
            if inspect.isclass(obj):
                for attr, member in vars(obj).items():
                    if attr.startswith("_") or not inspect.isfunction(member):
                        continue
                    if not member.__doc__ and not any(
                        getattr(base, attr, None) is not None and getattr(base, attr).__doc__
                        for base in obj.__mro__[1:]
                    ):
                        undocumented.append(f"{name}.{attr}")
    assert not undocumented, f"undocumented in {module_name}: {undocumented}"


#: The subpackages of mecanum_gym, each with those it may import (besides ``mecanum_gym.specs``).
LAYERS = {
    "physics": set(),
    "scenario": {"physics"},
    "envs": {"physics", "scenario"},
    "evaluation": {"physics", "scenario", "envs"},
}


def imported_modules(path: Path) -> set[str]:
    """The modules a file imports (``from a.b import c`` counts as ``a.b``)."""
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("layer", LAYERS)
def test_each_subpackage_imports_only_the_layers_below_it(layer: str) -> None:
    allowed = {"specs", layer, *LAYERS[layer]}
    for path in sorted((ROOT / "mecanum_gym" / layer).glob("*.py")):
        for module in imported_modules(path):
            parts = module.split(".")
            if parts[0] == "mecanum_gym":
                assert len(parts) > 1 and parts[1] in allowed, f"{path.name} imports {module}"
            assert parts[0] not in {"baselines", "agents", "train"}, f"{path.name} imports {module}"


@pytest.mark.slow
def test_the_env_and_the_controllers_run_without_the_rl_stack() -> None:
    """The layering of the packages: mecanum_gym imports neither baselines nor agents, and
    neither it nor baselines needs torch or Stable-Baselines3."""
    code = (
        "import sys, gymnasium as gym, mecanum_gym\n"
        "import mecanum_gym.evaluation.episodes, mecanum_gym.envs.rendering\n"
        "env = gym.make('MecanumTrack-v0'); env.reset(seed=0)\n"
        "assert not {'baselines', 'agents', 'train'} & set(sys.modules), sys.modules.keys()\n"
        "import baselines\n"
        "baselines.make('nnasmc', env).predict(env.reset(seed=0)[0])\n"
        "heavy = {'torch', 'stable_baselines3', 'matplotlib'} & set(sys.modules)\n"
        "assert not heavy, heavy\n"
    )
    result = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
