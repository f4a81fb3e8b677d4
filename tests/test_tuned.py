"""Tuned options files, the best of family, the search spaces and the statistics across seeds (no Ray)."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import baselines
from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv
from mecanum_gym.evaluation.episodes import evaluate
from train import tuned
from train.evaluate import main as evaluate_main
from train.evaluate import resolve_policy
from train.ray_cluster import check_address
from train.sweep_results import compare_runs, markdown_comparisons
from train.tune import (
    DEFAULTS_REFERENCE,
    SEARCH_SPACES,
    belief_space,
    default_constraint_reference,
    default_point,
    search_space,
)
from train.tuned import TuningRecord, best_of_family, read_options, tuned_policy, write_tuned

SHORT = {"duration": 6.0}


def record(controller: str, default: float, tuned_value: float, **options: object) -> TuningRecord:
    metrics = {"settled_rmse": default, "control_energy": 1.0, "chattering": 1.0}
    return TuningRecord(
        controller=controller,
        scenario="paper",
        trials=3,
        validation_seeds=[30000],
        objective="test",
        default=metrics,
        tuned={**metrics, "settled_rmse": tuned_value},
        options=dict(options),
    )


@pytest.fixture
def tuned_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setattr(tuned, "TUNED_DIR", tmp_path)
    return tmp_path


def test_every_default_lies_in_its_search_range_and_the_default_point_is_the_default_controller() -> None:
    env_kwargs = {"num_envs": 1}
    from mecanum_gym.envs.vector_env import MecanumTrackVectorEnv

    env = MecanumTrackVectorEnv(scenario="paper", **env_kwargs)
    for controller, space in SEARCH_SPACES.items():
        point = default_point(controller)
        for name, value in point.items():
            assert space[name].contains(value), (controller, name, value)
        assert baselines.make(controller, env, **point).options == baselines.make(controller, env).options
    assert "boundary_layer" not in default_point("smc")  # only searched with sat or tanh switching


def test_the_beliefs_are_searched_for_the_effects_a_preset_draws_within_its_ranges() -> None:
    s2r = belief_space("randomized_s2r")
    assert s2r["model_delay"].choices == (0.0, 0.01, 0.02) and s2r["model_latency"].choices == (
        0.0,
        0.01,
        0.02,
    )
    assert (s2r["model_time_constant"].low, s2r["model_time_constant"].high) == (0.0, 0.05)
    assert (s2r["model_coulomb_friction"].low, s2r["model_coulomb_friction"].high) == (0.0, 3.0)
    assert belief_space("paper") == {} and belief_space("paper_s2r", 0.005)["model_latency"].choices == (
        0.0,
        0.005,
        0.01,
    )
    assert set(search_space("mpc", "randomized_s2r")) == set(SEARCH_SPACES["mpc"]) | set(s2r)
    assert search_space("smc", "randomized_s2r") == SEARCH_SPACES["smc"]
    assert set(search_space("smc", "randomized_s2r", beliefs=True)) == set(SEARCH_SPACES["smc"]) | set(s2r)
    env = MecanumTrackVectorEnv(num_envs=1, scenario="randomized_s2r")
    for controller in baselines.CONTROLLERS:
        point = default_point(controller, search_space(controller, "randomized_s2r", beliefs=True))
        assert baselines.make(controller, env, **point).options == baselines.make(controller, env).options


def test_an_options_file_is_what_baselines_make_and_mecanum_eval_take(
    tuned_dir: Path, tmp_path: Path
) -> None:
    options_path, record_path = write_tuned(record("nnasmc", 1e-4, 5e-5, gamma=20.0, switching="sat"))
    assert options_path.name == "nnasmc_paper.yaml" and record_path.name == "nnasmc_paper.json"
    assert read_options(options_path) == {"gamma": 20.0, "switching": "sat"}
    from_file = evaluate(resolve_policy(f"nnasmc:{options_path}").factory, "paper", [0], SHORT)
    by_hand = evaluate(
        lambda env: baselines.make("nnasmc", env, gamma=20.0, switching="sat"), "paper", [0], SHORT
    )
    default = evaluate(lambda env: baselines.make("nnasmc", env), "paper", [0], SHORT)
    np.testing.assert_equal(from_file.episodes, by_hand.episodes)
    assert from_file.episodes[0]["settled_rmse"] != default.episodes[0]["settled_rmse"]
    # nnasmc:tuned finds the file of the scenario evaluated
    np.testing.assert_equal(
        evaluate(resolve_policy("nnasmc:tuned").factory, "paper", [0], SHORT).episodes, by_hand.episodes
    )
    out = tmp_path / "eval"
    status = evaluate_main(
        ["--policy", f"nnasmc:{options_path}", "--seeds", "0", "--duration", "6", "--out", str(out)]
    )
    assert status == 0 and (out / "summary.json").is_file()


def test_bad_options_files_are_refused_with_the_problem(tmp_path: Path, tuned_dir: Path) -> None:
    with pytest.raises(ValueError, match="no such options file"):
        resolve_policy(f"pid:{tmp_path / 'missing.yaml'}")
    listed = tmp_path / "list.yaml"
    listed.write_text("[1, 2]\n")
    with pytest.raises(ValueError, match="mapping of option names"):
        resolve_policy(f"pid:{listed}")
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text(yaml.safe_dump({"gaim": 1.0}))
    factory = resolve_policy(f"pid:{unknown}").factory
    with pytest.raises(ValueError, match=r"unknown pid option.*gaim"):
        evaluate(factory, "paper", [0], SHORT)
    with pytest.raises(ValueError, match="no tuned options of smc"):
        evaluate(resolve_policy("smc:tuned").factory, "paper", [0], SHORT)
    with pytest.raises(ValueError, match="unknown scenario 'nowhere'"):
        resolve_policy("best:nowhere")
    with pytest.raises(ValueError, match="no tuning record of"):
        resolve_policy("best:paper")
    with pytest.raises(ValueError, match="unknown policy"):
        resolve_policy("lqr:tuned")


def test_the_best_of_family_is_the_lowest_validation_error_tuned_or_default(tuned_dir: Path) -> None:
    write_tuned(record("pid", 3e-4, 2e-4, kp=3.0))
    write_tuned(record("smc", 2e-4, 2e-4, lambda1=20.0))  # tuning found nothing better
    write_tuned(record("nnasmc", 4e-5, 3e-5, gamma=80.0))
    best = best_of_family("paper")
    assert (best.controller, best.options_path, best.settled_rmse) == (
        "nnasmc",
        tuned_dir / "nnasmc_paper.yaml",
        3e-5,
    )
    write_tuned(record("nnasmc", 1e-4, 1e-4, gamma=80.0))
    write_tuned(record("pid", 3e-4, 3e-4, kp=3.0))
    assert best_of_family("paper").controller == "nnasmc"
    write_tuned(record("nnasmc", 5e-4, 5e-4))
    best = best_of_family("paper")  # the smc tie: its default wins
    assert (best.controller, best.options_path) == ("smc", None)
    policy = evaluate(tuned_policy("best:paper"), "paper", [0], SHORT)
    np.testing.assert_equal(
        policy.episodes, evaluate(lambda env: baselines.make("smc", env), "paper", [0], SHORT).episodes
    )
    np.testing.assert_equal(evaluate(tuned_policy("best"), "paper", [0], SHORT).episodes, policy.episodes)
    write_tuned(record("adrc", 6e-4, 1e-4, observer_bandwidth=40.0))  # the comparators compete too
    best = best_of_family("paper")
    assert (best.controller, best.options_path) == ("adrc", tuned_dir / "adrc_paper.yaml")
    best = best_of_family("paper", families=baselines.PAPER_CONTROLLERS)
    assert (best.controller, best.options_path) == ("smc", None)


def test_the_comparators_are_tuned_at_the_effort_of_the_paper_s_best(tuned_dir: Path) -> None:
    with pytest.raises(ValueError, match="no tuning record of"):
        default_constraint_reference("mpc", "paper")
    write_tuned(record("pid", 3e-4, 2e-4, kp=3.0))
    write_tuned(record("smc", 2e-4, 2e-4, lambda1=20.0))
    write_tuned(record("nnasmc", 4e-5, 3e-5, gamma=80.0))
    write_tuned(record("mpc", 1e-5, 1e-5, horizon=5))  # a comparator's record does not bound another
    assert default_constraint_reference("adrc", "paper") == "nnasmc:tuned"
    assert default_constraint_reference("mpc", "paper") == "nnasmc:tuned"
    for controller in baselines.PAPER_CONTROLLERS:
        assert default_constraint_reference(controller, "paper") == DEFAULTS_REFERENCE
    write_tuned(record("nnasmc", 4e-5, 4e-5, gamma=80.0))  # its default is as good: the default bounds
    write_tuned(record("pid", 5e-5, 5e-5, kp=3.0))
    assert default_constraint_reference("adrc", "paper") == "nnasmc"


def test_an_unreachable_or_malformed_cluster_address_is_refused() -> None:
    with pytest.raises(ValueError, match=r"cannot reach a Ray cluster at 127\.0\.0\.1:9"):
        check_address("127.0.0.1:9")
    with pytest.raises(ValueError, match="HOST:PORT"):
        check_address("somewhere")
    check_address(None)


def compare(scores: dict[int, float], failed: int, baseline_scores: list[float], **names: str) -> Any:
    """:func:`compare_runs` of config ``a``'s final models on ``paper`` against ``b``, or as ``names`` say."""
    given = {"config": "a", "model": "final", "scenario": "paper", "metric": "settled_rmse", "baseline": "b"}
    return compare_runs(scores=scores, failed=failed, baseline_scores=baseline_scores, **{**given, **names})


def test_comparisons_across_training_seeds_against_an_independent_computation() -> None:
    scores = {0: 1.0, 1: 2.0, 2: 3.0, 3: 10.0}
    comparison = compare(scores, 1, [2.5], baseline="nnasmc")
    values = np.array(list(scores.values()))
    assert comparison.mean == pytest.approx(values.mean())
    # the t quantile of 3 degrees of freedom at 97.5 %
    assert comparison.ci95 == pytest.approx(3.182446 * values.std(ddof=1) / 2.0, rel=1e-5)
    assert comparison.iqm == pytest.approx(2.5)  # the middle half of 1, 2, 3, 10
    assert comparison.improvement == pytest.approx(0.5)  # 1 and 2 beat 2.5; 3 and 10 do not
    assert (comparison.runs, comparison.failed) == (4, 1)
    relative = values / 2.5 - 1.0
    assert comparison.change == pytest.approx(relative.mean())
    assert comparison.change_ci95 == pytest.approx(3.182446 * relative.std(ddof=1) / 2.0, rel=1e-5)
    ties = compare({0: 1.0, 1: 1.0}, 0, [1.0, 1.0])
    assert ties.improvement == 0.5
    assert compare({0: 1.0}, 0, [2.0]).improvement == 1.0
    empty = compare({}, 2, [1.0], model="best")
    assert math.isnan(empty.mean) and math.isnan(empty.improvement) and empty.failed == 2
    table = markdown_comparisons([comparison, empty])
    assert "| a | final | paper | 4 | 1 | 4 ± 6.5 | 2.5 | 0.5 | +60.0 ± 259.8 % |" in table
    assert table.endswith("| a | best | paper | 0 | 2 | n/a | n/a | n/a | n/a |")
    with pytest.raises(ValueError, match="unknown metric"):
        compare(scores, 0, [1.0], metric="rmse")


def test_the_pareto_figure_has_every_policy_and_the_front(tmp_path: Path) -> None:
    from train.pareto import main as pareto_main

    out = tmp_path / "pareto"
    args = ["--scenario", "paper", "--seeds", "0", "--policy", "pid", "nnasmc", "--outer-kp", "2", "4", "8"]
    assert pareto_main([*args, "--out", str(out)]) == 0
    assert (out / "pareto_paper.png").stat().st_size > 10_000
    with (out / "pareto.csv").open() as file:
        points = {
            row["policy"]: (float(row["control_energy"]), float(row["settled_rmse"]))
            for row in csv.DictReader(file)
        }
    assert list(points) == ["pid", "nnasmc", "nnasmc outer_kp=2", "nnasmc outer_kp=4", "nnasmc outer_kp=8"]
    assert points["nnasmc outer_kp=4"] == points["nnasmc"]  # 4 is the default outer-loop gain
    assert points["nnasmc outer_kp=2"] != points["nnasmc outer_kp=8"]
    assert pareto_main(["--scenario", "moon", "--out", str(out)]) == 2


def test_a_failed_trial_is_reported_by_the_line_that_names_its_exception() -> None:
    from train.ray_cluster import trial_error

    wrapped = RuntimeError(
        "ray::ImplicitFunc.train() (pid=1)\nTraceback:\n  File x\nValueError: action has NaN entries"
    )
    assert trial_error(wrapped) == "ValueError: action has NaN entries"
    assert trial_error(RuntimeError("")) == "RuntimeError"


def test_an_options_file_that_is_not_yaml_is_refused_by_name(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("gamma: [1, 2\n")
    with pytest.raises(ValueError, match=r"bad\.yaml is not valid YAML"):
        read_options(path)
