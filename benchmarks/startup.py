"""Start-up costs, each in fresh Python processes: ``import mecanum_gym``, and the first steps of
the single and the vector env with an empty numba cache (compilation) and with a filled one.

The kernel is compiled with ``numba.njit(cache=True)``; ``NUMBA_CACHE_DIR`` points each measured
process at a cache directory of its own. The functions run in the subprocess import what they time
inside their clock, so this module imports nothing heavy at its top.
"""

from __future__ import annotations

import importlib
import tempfile
import time

from benchmarks.timing import Report, Sample, run_child


def import_seconds(module: str) -> float:
    """Seconds that ``import module`` takes in this (fresh) process."""
    start = time.perf_counter()
    importlib.import_module(module)
    return time.perf_counter() - start


def first_steps() -> dict[str, float]:
    """Seconds of each start-up phase: import, single env, vector env big enough to run in parallel.

    Each env phase builds the env, resets it and takes one step, so every kernel function it
    needs is compiled (or loaded from the cache) within the phase.
    """
    start = time.perf_counter()
    import gymnasium as gym
    import numpy as np

    import mecanum_gym
    from mecanum_gym.physics.kernel import PARALLEL_MIN_ROWS

    imported = time.perf_counter()
    env = gym.make(mecanum_gym.ENV_ID)
    env.reset(seed=0)
    env.step(np.zeros(4, dtype=np.float32))
    single = time.perf_counter()
    venv = gym.make_vec(mecanum_gym.ENV_ID, num_envs=PARALLEL_MIN_ROWS)
    venv.reset(seed=0)
    reset = time.perf_counter()
    venv.step(np.zeros((PARALLEL_MIN_ROWS, 4), dtype=np.float32))
    vector = time.perf_counter()
    return {
        "import": imported - start,
        "single env: make, reset, first step": single - imported,
        f"vector env (N = {PARALLEL_MIN_ROWS}): first step": vector - reset,
        "total (without the vector env's reset)": vector - start - (reset - single),
    }


def startup(report: Report, import_repeats: int, compile_repeats: int) -> None:
    """Import times, then compile (empty cache) and cached start, ``compile_repeats`` pairs."""
    for module in ("gymnasium", "mecanum_gym"):
        seconds = Sample(
            tuple(run_child("startup", "import_seconds", {"module": module}) for _ in range(import_repeats))
        )
        report.line(f"import {module} (fresh process)", seconds.format("s"))
    phases: dict[str, dict[str, list[float]]] = {"empty": {}, "filled": {}}
    for _ in range(compile_repeats):
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            for cache_state in ("empty", "filled"):  # the second process finds the first one's cache
                result = run_child("startup", "first_steps", env={"NUMBA_CACHE_DIR": cache})
                for phase, seconds in result.items():
                    phases[cache_state].setdefault(phase, []).append(seconds)
    for cache_state, label in (("empty", "first compile"), ("filled", "cached start")):
        for phase, values in phases[cache_state].items():
            report.line(f"{label}: {phase}", Sample(tuple(values)).format("s"))
