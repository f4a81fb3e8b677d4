"""PPO training throughput over SB3's ``DummyVecEnv`` of the single env and over ``NativeVecEnv``.

Both runs use the same PPO (MlpPolicy, 8 envs, one torch thread) and the same number of steps, with
the usual episode monitor (``Monitor`` per env from ``make_vec_env``, ``VecMonitor`` over the
adapter). They train alternately, a part at a time, so that a change of the machine's load falls
on both. Reported: env steps per second of the whole run (rollouts and gradient updates) and of
the rollout phase alone, where the two vec envs differ; a callback times every rollout.
"""

from __future__ import annotations

import time

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecMonitor

import mecanum_gym
from agents.native_vec_env import make_native_vec_env
from benchmarks.timing import Report, Sample

NUM_ENVS = 8


class RolloutTimer(BaseCallback):
    """Seconds of every rollout phase of the training run."""

    def __init__(self) -> None:
        super().__init__()
        self.seconds: list[float] = []
        self._start = 0.0

    def _on_rollout_start(self) -> None:
        self._start = time.perf_counter()

    def _on_rollout_end(self) -> None:
        self.seconds.append(time.perf_counter() - self._start)

    def _on_step(self) -> bool:
        return True


def sb3_throughput(report: Report, *, n_steps: int, rollouts: int, rounds: int) -> None:
    """PPO over both vec envs, ``rollouts`` rollouts each, run alternately in ``rounds`` parts."""
    torch.set_num_threads(1)
    venvs = {
        "NativeVecEnv + VecMonitor": VecMonitor(make_native_vec_env(NUM_ENVS, seed=0)),
        "DummyVecEnv of Monitor(single env)": make_vec_env(mecanum_gym.ENV_ID, n_envs=NUM_ENVS, seed=0),
    }
    models = {
        label: PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=64, seed=0, device="cpu")
        for label, venv in venvs.items()
    }
    for model in models.values():  # warm-up: one untimed rollout and update each
        model.learn(n_steps * NUM_ENVS)
    timers = {label: RolloutTimer() for label in models}
    seconds = dict.fromkeys(models, 0.0)
    part = n_steps * NUM_ENVS * (rollouts // rounds)
    for _ in range(rounds):
        for label, model in models.items():
            start = time.perf_counter()
            model.learn(part, callback=timers[label], reset_num_timesteps=False)
            seconds[label] += time.perf_counter() - start
    overall = {label: part * rounds / seconds[label] for label in models}
    in_rollouts = {
        label: Sample(tuple(n_steps * NUM_ENVS / s for s in timer.seconds)) for label, timer in timers.items()
    }
    for label, venv in venvs.items():
        venv.close()
        report.line(f"PPO, {NUM_ENVS} envs, {label}", f"{overall[label]:.0f} env-steps/s overall")
        report.line(
            "  rollout phase only", in_rollouts[label].format(" env-steps/s").replace("reps", "rollouts")
        )
    native, dummy = venvs
    report.line(
        "ratio NativeVecEnv / DummyVecEnv",
        f"{overall[native] / overall[dummy]:.2f}x overall, "
        f"{in_rollouts[native].median / in_rollouts[dummy].median:.2f}x in rollouts (medians)",
    )
    report.line(
        "run", f"n_steps {n_steps}, {rounds} x {rollouts // rounds} rollouts of {n_steps * NUM_ENVS} steps"
    )
