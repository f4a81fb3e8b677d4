"""Cost of one ``predict`` call of each scripted controller, for one robot and for a batch of 64.

The controllers compute with numpy on arrays of a few entries per robot, so for one robot a
call is mostly numpy's per-call overhead, and for a batch that overhead is shared by the robots.
Each controller is called on observations recorded from the native vector env under the
controller itself (``randomized`` scenario), one after the other; the native vector env's step at
the same batch size is timed alongside, as the peer: the controller's share of a closed-loop step
is ``call / (call + env step)``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym

import baselines
import mecanum_gym
from benchmarks.timing import Report, Sample, calibrate, interleaved

#: The batch sizes timed: one robot (the single env, ``DummyVecEnv``) and the training batch.
BATCHES = (1, 64)
RECORDED_STEPS = 200


class ControllerLoop:
    """``predict`` of one controller called on recorded observations, ``count`` calls a repetition.

    :param name: a controller of :data:`baselines.CONTROLLERS`, or ``"env"`` for the native
        vector env's step with the recorded actions.
    :param batch: the number of robots.
    :param seconds: the duration of one repetition, s.
    """

    def __init__(self, name: str, batch: int, seconds: float) -> None:
        self.name = name
        self.env = gym.make_vec(
            mecanum_gym.ENV_ID, num_envs=batch, vectorization_mode="vector_entry_point", scenario="randomized"
        )
        driver = baselines.make("nnasmc" if name == "env" else name, self.env)
        obs, _ = self.env.reset(seed=0)
        self.observations, self.actions = [], []
        for _ in range(RECORDED_STEPS):
            action, _ = driver.predict(obs)
            self.observations.append(obs)
            self.actions.append(action)
            obs, *_ = self.env.step(action)
        self.policy = driver
        self.count = calibrate(self._run, seconds)

    def _run(self, count: int) -> float:
        step: Callable[[Any], object]
        if self.name == "env":
            step, inputs = self.env.step, self.actions
        else:
            step, inputs = self.policy.predict, self.observations
        start = time.perf_counter()
        for k in range(count):
            step(inputs[k % RECORDED_STEPS])
        return time.perf_counter() - start

    def seconds_per_call(self) -> float:
        """Seconds per call, one repetition."""
        return self._run(self.count) / self.count


def controller_calls(report: Report, repeats: int, seconds: float) -> None:
    """Microseconds per call of PID, SMC and NNASMC at batch 1 and 64, and of the env step."""
    names = (*baselines.CONTROLLERS, "env")
    for batch in BATCHES:
        loops = [ControllerLoop(name, batch, seconds) for name in names]
        samples = dict(
            zip(names, interleaved([loop.seconds_per_call for loop in loops], repeats), strict=True)
        )
        env = samples.pop("env")
        us = Sample(tuple(1e6 * v for v in env.values))
        report.line(f"native vector env step, batch {batch}", us.format(" us", prefixes=False))
        for name, sample in samples.items():
            us = Sample(tuple(1e6 * v for v in sample.values))
            per_robot = f"{1e6 * sample.median / batch:.2g} us per robot; " if batch > 1 else ""
            report.line(
                f"{name}.predict, batch {batch}",
                f"{us.format(' us', prefixes=False)}; {per_robot}"
                f"{sample.median / env.median:.2f}x the env step",
            )
