"""Env steps per second: the single env against CartPole, the native vector env against
``SyncVectorEnv``, both with numba's JIT turned off, and the vector env with the real-robot effects
of ``randomized_s2r`` against the rigid ``randomized``.

Every loop is warmed up first (the first call compiles the kernel) and calibrated so that one
repetition runs about ``seconds``; its rate is steps over wall time. Resets on episode ends are
part of the loop. Loops compared in a ratio alternate repetition by repetition, so that a change
in the machine's load falls on both.

Under random actions the robots of a freshly reset vector env run for a few hundred steps before
the first leave the error bound; from then on some of them start a new episode at every step.
The loops of the targets at N = 16384 first run :data:`SUSTAINED_WARMUP` steps, so that they time
that sustained regime, episode starts included, not the first steps of a batch just reset.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numba
import numpy as np

import mecanum_gym
from benchmarks.timing import Report, Sample, calibrate, interleaved, run_child

CARTPOLE_ID = "CartPole-v1"

#: Untimed steps before the sustained loops: past the first episode ends under random actions.
SUSTAINED_WARMUP = 600


class EpisodeLoop:
    """``gym.make(env_id)`` stepped with a fixed action, reset on episode end.

    :param env_id: ``MecanumTrack-v0`` (zero torques) or ``CartPole-v1`` (action 0).
    :param seconds: the duration of one repetition, s.
    """

    def __init__(self, env_id: str, seconds: float) -> None:
        self.env = gym.make(env_id)
        self.env.reset(seed=0)
        self.action: Any = 0 if env_id == CARTPOLE_ID else np.zeros(4, dtype=np.float32)
        self.steps = calibrate(self._run, seconds)

    def _run(self, steps: int) -> float:
        env, action = self.env, self.action
        start = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return time.perf_counter() - start

    def rate(self) -> float:
        """Steps per second of one repetition."""
        return self.steps / self._run(self.steps)


class ActionLoop:
    """A vector env (Gymnasium's or SB3's) stepped with pre-drawn random actions.

    The actions, one ``(num_envs, 4)`` array per step, are drawn before any timed repetition.

    :param env: the env, already reset; it has ``num_envs`` and ``step(actions)``.
    :param seconds: the duration of one repetition, s.
    :param warmup: untimed steps before the calibration (with actions of their own).
    """

    def __init__(self, env: Any, seconds: float, seed: int = 0, warmup: int = 0) -> None:
        self.env = env
        self.num_envs = env.num_envs
        self._rng = np.random.default_rng(seed)
        for _ in range(warmup):
            env.step(self._rng.uniform(-1.0, 1.0, size=(self.num_envs, 4)).astype(np.float32))
        self._actions: list[np.ndarray] = []
        self.steps = calibrate(self._run, seconds)
        self._run(self.steps)  # draws the rest of the actions

    def _run(self, steps: int) -> float:
        while len(self._actions) < steps:
            self._actions.append(self._rng.uniform(-1.0, 1.0, size=(self.num_envs, 4)).astype(np.float32))
        env, actions = self.env, self._actions
        start = time.perf_counter()
        for k in range(steps):
            env.step(actions[k])
        return time.perf_counter() - start

    def rate(self) -> float:
        """Env-steps per second of one repetition."""
        return self.steps * self.num_envs / self._run(self.steps)


class VectorLoop(ActionLoop):
    """``gym.make_vec(..., vectorization_mode=mode)`` as an :class:`ActionLoop`.

    :param num_envs: the batch size.
    :param mode: ``"vector_entry_point"`` (the native vector env) or ``"sync"``.
    :param seconds: the duration of one repetition, s.
    :param scenario: the scenario preset.
    :param warmup: untimed steps after the reset (:data:`SUSTAINED_WARMUP` for the sustained regime).
    """

    def __init__(
        self,
        num_envs: int,
        mode: str,
        seconds: float,
        seed: int = 0,
        scenario: str = "paper",
        warmup: int = 0,
    ) -> None:
        env = gym.make_vec(mecanum_gym.ENV_ID, num_envs=num_envs, vectorization_mode=mode, scenario=scenario)
        env.reset(seed=seed)
        super().__init__(env, seconds, seed, warmup)


def single_env_rates(env_id: str, repeats: int, seconds: float) -> list[float]:
    """Steps per second of an :class:`EpisodeLoop`, one per repetition (subprocess entry point)."""
    loop = EpisodeLoop(env_id, seconds)
    return [loop.rate() for _ in range(repeats)]


def vector_rates(num_envs: int, mode: str, repeats: int, seconds: float) -> list[float]:
    """Env-steps per second of a :class:`VectorLoop`, one per repetition (subprocess entry point)."""
    loop = VectorLoop(num_envs, mode, seconds)
    return [loop.rate() for _ in range(repeats)]


def single_env_vs_cartpole(report: Report, repeats: int, seconds: float) -> None:
    """Single ``MecanumTrack-v0`` against CartPole-v1 through ``gym.make``, the same loop."""
    ours, cartpole = interleaved(
        [EpisodeLoop(mecanum_gym.ENV_ID, seconds).rate, EpisodeLoop(CARTPOLE_ID, seconds).rate], repeats
    )
    ratios = Sample(tuple(m / c for m, c in zip(ours.values, cartpole.values, strict=True)))
    report.line(f"gym.make({mecanum_gym.ENV_ID!r}), zero action", ours.format(" steps/s"))
    report.line(f"gym.make({CARTPOLE_ID!r}), action 0", cartpole.format(" steps/s"))
    report.line("ratio MecanumTrack / CartPole (per rep pair)", ratios.format("x", prefixes=False))
    report.check("single env >= 0.5x CartPole-v1", f"{ratios.median:.2f}x", ratios.median >= 0.5)


def vector_env(
    report: Report, native_sizes: tuple[int, ...], sync_sizes: tuple[int, ...], repeats: int, seconds: float
) -> None:
    """The native vector env at ``native_sizes`` robots, against ``SyncVectorEnv`` at ``sync_sizes``."""
    for n in sorted(set(native_sizes) | set(sync_sizes)):
        modes = [mode for mode, sizes in (("native", native_sizes), ("sync", sync_sizes)) if n in sizes]
        loops = [
            VectorLoop(n, "vector_entry_point" if mode == "native" else "sync", seconds) for mode in modes
        ]
        samples = dict(zip(modes, interleaved([loop.rate for loop in loops], repeats), strict=True))
        for loop in loops:
            loop.env.close()
        del loops  # SyncVectorEnv at large N holds hundreds of MB
        if "native" in samples:
            report.line(f"native vector env, N = {n}", samples["native"].format(" env-steps/s"))
        if "sync" in samples:
            report.line(f"SyncVectorEnv over the single env, N = {n}", samples["sync"].format(" env-steps/s"))
        if len(samples) == 2:
            ratios = Sample(
                tuple(a / b for a, b in zip(samples["native"].values, samples["sync"].values, strict=True))
            )
            report.line(f"ratio native / sync at N = {n} (per rep pair)", ratios.format("x", prefixes=False))
            if n == 16384:
                report.check(
                    "native vs sync at N = 16384 >= 20x", f"{ratios.median:.1f}x", ratios.median >= 20
                )
        if n == 16384 and "native" in samples:
            loop = VectorLoop(n, "vector_entry_point", seconds, warmup=SUSTAINED_WARMUP)
            sustained = Sample(tuple(loop.rate() for _ in range(repeats)))
            loop.env.close()
            report.line(
                f"native vector env, N = {n}, sustained (after {SUSTAINED_WARMUP} steps)",
                sustained.format(" env-steps/s"),
            )
            rate = sustained.median
            report.check(
                "native vector env at N = 16384 >= 2M env-steps/s (sustained)",
                f"{rate / 1e6:.2f}M/s",
                rate >= 2e6,
            )
            serial_parts(report, n, seconds)


def compare_scenarios(
    report: Report, num_envs: int, repeats: int, seconds: float, rigid: str, other: str, what: str
) -> tuple[Sample, Sample, Sample]:
    """The native vector env on preset ``other`` against preset ``rigid``, interleaved, each in its
    sustained regime (after :data:`SUSTAINED_WARMUP` steps); prints both.

    :return: the two rates and their ratios ``other / rigid`` per repetition pair.
    """
    loops = [
        VectorLoop(num_envs, "vector_entry_point", seconds, scenario=name, warmup=SUSTAINED_WARMUP)
        for name in (rigid, other)
    ]
    base, changed = interleaved([loop.rate for loop in loops], repeats)
    ratios = Sample(tuple(c / b for c, b in zip(changed.values, base.values, strict=True)))
    for name, what_it_is, sample in ((rigid, "rigid", base), (other, what, changed)):
        label = f"native vector env, N = {num_envs}, {name} ({what_it_is}, sustained)"
        report.line(label, sample.format(" env-steps/s"))
    report.line(f"ratio {other} / {rigid} (per rep pair)", ratios.format("x", prefixes=False))
    return base, changed, ratios


def effects_vs_rigid(report: Report, num_envs: int, repeats: int, seconds: float) -> None:
    """The native vector env on ``randomized_s2r`` (every real-robot effect on) against ``randomized``."""
    _, _, ratios = compare_scenarios(
        report, num_envs, repeats, seconds, "randomized", "randomized_s2r", "effects"
    )
    report.check(
        f"randomized_s2r vs randomized at N = {num_envs} >= 0.6x",
        f"{ratios.median:.2f}x",
        ratios.median >= 0.6,
    )


def without_jit(report: Report, repeats: int, seconds: float) -> None:
    """The single-env loop and the native vector env at N = 1024, each in a subprocess with numba's
    JIT on and with ``NUMBA_DISABLE_JIT=1`` (the same kernel source run by the Python interpreter).
    """
    loops: dict[str, tuple[str, dict[str, Any], str]] = {
        "single env": ("single_env_rates", {"env_id": mecanum_gym.ENV_ID}, " steps/s"),
        "native vector env, N = 1024": (
            "vector_rates",
            {"num_envs": 1024, "mode": "vector_entry_point"},
            " env-steps/s",
        ),
    }
    for label, (function, kwargs, unit) in loops.items():
        rates = {}
        for jit, env in (
            ("compiled", {"NUMBA_DISABLE_JIT": ""}),
            ("pure Python", {"NUMBA_DISABLE_JIT": "1"}),
        ):
            args = {**kwargs, "repeats": repeats, "seconds": seconds}
            rates[jit] = Sample(tuple(run_child("env_throughput", function, args, env=env)))
            report.line(f"{label}, {jit} kernel (subprocess)", rates[jit].format(unit))
        ratio = rates["compiled"].median / rates["pure Python"].median
        report.line(f"{label}: ratio compiled / pure Python", f"{ratio:.0f}x (medians)")


class _Stopwatch:
    """Wraps a callable and adds the seconds of each call to ``total``."""

    def __init__(self, run: Any) -> None:
        self.run, self.total = run, 0.0

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return self.run(*args, **kwargs)
        finally:
            self.total += time.perf_counter() - start


def step_parts(num_envs: int, seconds: float, threads: int) -> dict[str, float]:
    """Milliseconds per step of the native vector env's parts, in the sustained regime under random
    actions, with the kernel on ``threads`` threads (subprocess entry point).

    ``kernel`` is the compiled step of every robot (its only parallel part), ``infos`` the fresh
    copies of ``info``, ``episode starts`` the draws and rows of the robots restarted, ``step`` all
    of ``env.step``; the rest of it is the action checks and the copies of the observation and reward.
    """
    numba.set_num_threads(threads)
    loop = VectorLoop(num_envs, "vector_entry_point", seconds, warmup=SUSTAINED_WARMUP)
    env = loop.env.unwrapped
    parts = {
        "kernel": _Stopwatch(env.sim.step),
        "infos": _Stopwatch(env._infos),
        "episode starts": _Stopwatch(env._load),
    }
    env.sim.step, env._infos, env._load = parts["kernel"], parts["infos"], parts["episode starts"]
    elapsed = loop._run(loop.steps)
    out = {name: 1e3 * watch.total / loop.steps for name, watch in parts.items()}
    out["step"] = 1e3 * elapsed / loop.steps
    return out


def serial_parts(report: Report, num_envs: int, seconds: float) -> None:
    """Where a step's time goes at ``num_envs`` robots, with the kernel on one thread and on all,
    each in a fresh process: what runs serially (infos, episode starts, the rest) against the
    kernel, and how much the kernel gains from the threads.
    """
    runs = {
        threads: run_child(
            "env_throughput", "step_parts", {"num_envs": num_envs, "seconds": seconds, "threads": threads}
        )
        for threads in (1, numba.config.NUMBA_NUM_THREADS)
    }
    for threads, parts in runs.items():
        rest = parts["step"] - parts["kernel"] - parts["infos"] - parts["episode starts"]
        report.line(
            f"step at N = {num_envs}, kernel on {threads} thread(s), ms",
            f"{parts['step']:.2f}: kernel {parts['kernel']:.2f}, infos {parts['infos']:.2f}, "
            f"episode starts {parts['episode starts']:.2f}, rest {rest:.2f}",
        )
    one, many = runs[1], runs[numba.config.NUMBA_NUM_THREADS]
    serial = many["step"] - many["kernel"]
    report.line(
        f"kernel speed-up on {numba.config.NUMBA_NUM_THREADS} threads; serial share of a step",
        f"{one['kernel'] / many['kernel']:.2f}x; {serial / many['step']:.0%} ({serial:.2f} ms)",
    )
