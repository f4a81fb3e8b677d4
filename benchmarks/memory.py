"""Peak resident memory of the native vector env against the number of robots.

One fresh process per batch size builds the env, resets it and takes some steps, then reads its
peak RSS (``ru_maxrss``); a baseline process only imports the same modules. A least-squares line
through ``(N, RSS - baseline)`` gives the bytes per robot (slope) and the fixed cost (intercept,
mostly the compiled kernel loaded at the first call); the largest distance of a point from the
line shows how linear it is.
"""

from __future__ import annotations

import resource
import sys

import gymnasium as gym
import numpy as np

import mecanum_gym
import mecanum_gym.envs.vector_env
from benchmarks.timing import Report, run_child, si
from mecanum_gym.physics.kernel import PARALLEL_MIN_ROWS

STEPS = 20


def peak_rss(num_envs: int) -> dict[str, float]:
    """Peak RSS (bytes) of this process after ``num_envs`` robots were reset and stepped.

    With ``num_envs = 0`` only the imports above have run. Also returns the bytes per robot of the
    simulator's numpy arrays.
    """
    array_bytes = 0.0
    if num_envs:
        env = gym.make_vec(mecanum_gym.ENV_ID, num_envs=num_envs)
        assert isinstance(env, mecanum_gym.envs.vector_env.MecanumTrackVectorEnv)
        env.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1.0, 1.0, size=(num_envs, 4)).astype(np.float32)
        for _ in range(STEPS):
            env.step(actions)
        array_bytes = sum(a.nbytes for a in env.sim.batch) / num_envs
    # Linux reports kilobytes, macOS bytes.
    scale = 1 if sys.platform == "darwin" else 1024
    return {
        "rss": float(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale),
        "array_bytes": array_bytes,
    }


def memory(report: Report, sizes: tuple[int, ...]) -> None:
    """Peak RSS at each of ``sizes`` robots, minus the baseline, and the linear fit."""
    # A first run fills the kernel cache if the kernel changed, so no measured run compiles.
    run_child("memory", "peak_rss", {"num_envs": PARALLEL_MIN_ROWS})
    baseline = run_child("memory", "peak_rss", {"num_envs": 0})["rss"]
    report.line("baseline: imports only", f"{si(baseline)}B")
    results = [run_child("memory", "peak_rss", {"num_envs": n}) for n in sizes]
    extra = np.array([r["rss"] - baseline for r in results])
    slope, intercept = np.polyfit(np.asarray(sizes, dtype=float), extra, 1)
    for n, result, above in zip(sizes, results, extra, strict=True):
        report.line(
            f"N = {n}: peak RSS; above baseline",
            f"{si(result['rss'])}B; {si(above)}B = fixed + {(above - intercept) / n:.0f} B/robot "
            f"(simulator arrays: {result['array_bytes']:.0f} B/robot)",
        )
    worst = float(np.max(np.abs(extra - (slope * np.asarray(sizes) + intercept))))
    report.line(
        "linear fit of RSS above baseline",
        f"{slope:.0f} B/robot + {si(intercept)}B fixed; largest residual {si(worst)}B "
        f"({100 * worst / extra.max():.1f}% of the largest)",
    )
