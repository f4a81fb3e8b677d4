"""Checks of the repository's own state, run by ``.ci/run`` after the tests (not unit tests).

- CI runs the README's test command verbatim, and the README's first command is the paper's;
- the shipped training configs follow their naming rules and keep the values the README reports;
- the tuned base config carries the options of the tuned file it was made from;
- the shipped agents (model, description, VecNormalize file) are package data of ``agents``.

Each failed check prints one line; the exit status is the number of failures.
"""

from __future__ import annotations

import fnmatch
import json
import re
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "train" / "configs"
#: The shipped training configs.
CONFIG_NAMES = (
    "residual_sac", "sac", "residual_td3", "td3", "residual_ppo", "ppo",
    "residual_ppo_s2r", "residual_ppo_s2r_tuned",
)  # fmt: skip
#: The shipped agents: a residual on NNASMC, and a residual with a reference shift on the tuned SMC.
SHIPPED_AGENTS = ("residual_ppo", "residual_ppo_s2r")


def ci_runs_the_readme_test_command() -> None:
    """The README's first two ``bash`` blocks: the paper's command, then the test command, which CI runs."""
    blocks = re.findall(r"```bash\n(.*?)\n```", (ROOT / "README.md").read_text(), flags=re.S)[:2]
    assert len(blocks) == 2, "the README has fewer than two bash blocks"
    main, tests = blocks
    assert "mecanum-paper" in main, f"the README's first command is not mecanum-paper: {main!r}"
    assert "pytest" in tests, f"the README's second command runs no tests: {tests!r}"
    assert tests.strip() in (ROOT / ".ci" / "run").read_text(), f".ci/run does not run {tests.strip()!r}"


def shipped_configs_follow_their_names() -> None:
    """``residual_*`` configs compose with a zero-initialised actor; ``*_s2r*`` train on randomized_s2r."""
    from train.train import load_config

    for name in CONFIG_NAMES:
        config = load_config(CONFIGS / f"{name}.yaml")
        residual = name.startswith("residual_")
        assert config.name == name, f"{name}.yaml names its run {config.name!r}"
        assert (config.residual is not None) == residual, f"{name}: residual is {config.residual}"
        assert config.zero_init == residual, f"{name}: zero_init is {config.zero_init}"
        scenario = "randomized_s2r" if "_s2r" in name else "randomized"
        assert config.env["scenario"] == scenario, f"{name}: trains on {config.env['scenario']!r}"
        assert config.evaluation.seed >= 20_000, f"{name}: validation seeds overlap the test seeds"


def the_s2r_config_keeps_its_reported_values() -> None:
    """The s2r residual observes 4 steps of history on SMC at scale 0.3, with the millimetre reward."""
    from train.train import load_config

    config = load_config(CONFIGS / "residual_ppo_s2r.yaml")
    assert config.residual is not None and config.training_reward is not None
    got = (config.residual.base, config.residual.scale, config.residual.history)
    assert got == ("smc", 0.3, 4), f"residual_ppo_s2r: base, scale, history are {got}"
    assert config.policy_spec().observation_shape == (15 + 4 + 4 * 11,)
    assert config.training_reward.position_scale == 0.002


def the_tuned_base_config_carries_the_tuned_options() -> None:
    """``residual_ppo_s2r_tuned`` runs on the tuned SMC, with the tuned controller's effort as reference."""
    from train.train import load_config

    config = load_config(CONFIGS / "residual_ppo_s2r_tuned.yaml")
    tuned = json.loads((CONFIGS / "tuned" / "smc_randomized_s2r.json").read_text())
    assert config.residual is not None and config.training_reward is not None
    assert config.residual.base == tuned["controller"] == "smc"
    assert config.residual.base_options == tuned["options"], "the tuned options differ from the tuned file"
    # the tuned controller's mean squared normalised torque (30 s, 4 wheels, 30 N m)
    effort = tuned["tuned"]["control_energy"] / (30.0 * 4 * 30.0**2)
    reference = config.training_reward.effort_reference
    assert abs(reference / effort - 1.0) <= 1e-2, f"effort_reference {reference} is not {effort:.4g}"


def shipped_agents_are_package_data() -> None:
    """The model, its description and the VecNormalize file it names are installed with ``agents``."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = project["tool"]["setuptools"]["package-data"]["agents"]
    for name in SHIPPED_AGENTS:
        model = ROOT / "agents" / "pretrained" / f"{name}.zip"
        description = json.loads(model.with_suffix(".json").read_text())
        for path in (model, model.with_suffix(".json"), model.with_name(description["vecnormalize"])):
            assert path.is_file(), f"{path} is missing"
            relative = path.relative_to(ROOT / "agents").as_posix()
            assert any(fnmatch.fnmatch(relative, p) for p in patterns), f"{relative} is not package data"


CHECKS: tuple[Callable[[], None], ...] = (
    ci_runs_the_readme_test_command,
    shipped_configs_follow_their_names,
    the_s2r_config_keeps_its_reported_values,
    the_tuned_base_config_carries_the_tuned_options,
    shipped_agents_are_package_data,
)


def main() -> int:
    """Run every check; the number of those that fail."""
    failed = 0
    for check in CHECKS:
        try:
            check()
        except AssertionError as error:
            failed += 1
            print(f"{check.__name__}: {error}", file=sys.stderr)
    print(f"{len(CHECKS) - failed} of {len(CHECKS)} repository checks passed")
    return failed


if __name__ == "__main__":
    sys.exit(main())
