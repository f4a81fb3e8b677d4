"""The comparators' cost: the tuned MPC and ADRC against the tuned SMC, 100 ``randomized_s2r`` episodes each.

Each is one ``mecanum_gym.evaluation.evaluate`` call on the held-out test seeds 10000-10099, all in
the same run (after a warm-up), with the options ``mecanum-tune`` wrote
(``train/configs/tuned/<controller>_randomized_s2r.yaml``; a controller without one runs its
defaults, and the line says so). The MPC solves one OSQP problem per robot and step; the target
holds it to 50 times the SMC's time.
"""

from __future__ import annotations

import time
from functools import partial
from typing import Any

import baselines
from benchmarks.timing import Report, Sample
from mecanum_gym.evaluation.episodes import evaluate
from train.tuned import read_options, tuned_paths

SCENARIO = "randomized_s2r"
SEEDS = range(10_000, 10_100)
CONTROLLERS = ("smc", "adrc", "mpc")


def tuned_options(controller: str) -> dict[str, Any] | None:
    """The tuned options of ``controller`` on :data:`SCENARIO`, or None if it has none."""
    path = tuned_paths(controller, SCENARIO)[0]
    return read_options(path) if path.is_file() else None


def comparator_speed(report: Report, repeats: int) -> None:
    """Seconds per 100 episodes of each controller, and the MPC's and ADRC's ratio to the SMC's."""
    options = {name: tuned_options(name) for name in CONTROLLERS}
    factories = {name: partial(baselines.make, name, **(options[name] or {})) for name in CONTROLLERS}
    for name in CONTROLLERS:
        evaluate(factories[name], SCENARIO, [10_000], {"duration": 1.0})  # warm-up
    times: dict[str, list[float]] = {name: [] for name in CONTROLLERS}
    settled: dict[str, float] = {}
    for _ in range(repeats):
        for name in CONTROLLERS:
            start = time.perf_counter()
            result = evaluate(factories[name], SCENARIO, SEEDS)
            times[name].append(time.perf_counter() - start)
            settled[name] = result.summary["settled_rmse"]["mean"]
    samples = {name: Sample(tuple(values)) for name, values in times.items()}
    for name in CONTROLLERS:
        which = "tuned" if options[name] is not None else "default options (no tuned file)"
        report.line(
            f"{name} ({which}) on {SCENARIO}, {len(SEEDS)} episodes",
            f"{samples[name].format('s')}; settled RMSE {1e3 * settled[name]:.3f} mm",
        )
    for name in ("adrc", "mpc"):
        report.line(f"{name} / smc", f"{samples[name].median / samples['smc'].median:.1f}x")
    ratio = samples["mpc"].median / samples["smc"].median
    report.check(
        f"tuned MPC x 100 {SCENARIO} episodes <= 50x the tuned SMC's", f"{ratio:.1f}x", ratio <= 50.0
    )
