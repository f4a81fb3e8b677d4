"""Wall time of the batched evaluation: PID, SMC and NNASMC on ``paper``, 100 seeds each.

Each call of ``mecanum_gym.evaluation.episodes.evaluate`` runs the episodes side by side in the native
vector env and computes the metrics. Timed twice: end to end in a fresh process (imports, cached
kernel, three evaluations), and within this process after a warm-up.
"""

from __future__ import annotations

import time
from functools import partial

import baselines
from benchmarks.timing import Report, Sample, run_child, timed
from mecanum_gym.evaluation.episodes import evaluate

SCENARIO = "paper"


def evaluate_controllers(num_seeds: int) -> dict[str, dict[str, float]]:
    """Seconds and mean position RMSE (m) of each controller over seeds ``0 .. num_seeds - 1``."""
    out = {}
    for name in baselines.PAPER_CONTROLLERS:
        start = time.perf_counter()
        result = evaluate(partial(baselines.make, name), SCENARIO, range(num_seeds))
        out[name] = {
            "seconds": time.perf_counter() - start,
            "position_rmse": result.summary["position_rmse"]["mean"],
        }
    return out


def evaluation(report: Report, *, num_seeds: int, repeats: int, fresh_repeats: int) -> None:
    """In-process timings per controller, and fresh-process end-to-end timings against 10 s."""
    evaluate_controllers(1)  # compiles or loads the kernel and warms every controller up
    runs = [evaluate_controllers(num_seeds) for _ in range(repeats)]
    for name in baselines.PAPER_CONTROLLERS:
        seconds = Sample(tuple(run[name]["seconds"] for run in runs))
        report.line(
            f"{name} on {SCENARIO}, {num_seeds} seeds (in process)",
            f"{seconds.format('s')}; position RMSE {runs[0][name]['position_rmse']:.4f} m",
        )
    total = Sample(tuple(sum(r["seconds"] for r in run.values()) for run in runs))
    report.line("all three (in process)", total.format("s"))
    fresh = Sample(
        tuple(
            timed(lambda: run_child("evaluation_speed", "evaluate_controllers", {"num_seeds": num_seeds}))
            for _ in range(fresh_repeats)
        )
    )
    report.line("all three, fresh process end to end", fresh.format("s"))
    report.check(
        f"evaluation of 3 controllers x {num_seeds} seeds <= 10 s end to end",
        f"{fresh.median:.2f} s",
        fresh.median <= 10.0,
    )
