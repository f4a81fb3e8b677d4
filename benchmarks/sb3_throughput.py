"""PPO training throughput over SB3's ``DummyVecEnv`` of the single env and over ``NativeVecEnv``.

Both runs use the same PPO (MlpPolicy, 8 envs, one torch thread) and the same number of steps, with
the usual episode monitor (``Monitor`` per env from ``make_vec_env``, ``VecMonitor`` over the
adapter). Reported: env steps per second of the whole run (rollouts and gradient updates) and of
the rollout phase alone, where the two vec envs differ; a callback times every rollout.
"""

from __future__ import annotations

import time

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv, VecMonitor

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


def train(venv: VecEnv, n_steps: int, rollouts: int) -> tuple[float, Sample]:
    """Env steps per second of a PPO run of ``rollouts`` rollouts, and of each rollout phase."""
    model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=64, seed=0, device="cpu")
    timer = RolloutTimer()
    total = n_steps * NUM_ENVS * rollouts
    start = time.perf_counter()
    model.learn(total, callback=timer)
    elapsed = time.perf_counter() - start
    venv.close()
    return total / elapsed, Sample(tuple(n_steps * NUM_ENVS / s for s in timer.seconds))


def sb3_throughput(report: Report, n_steps: int, rollouts: int) -> None:
    """Both runs, the adapter's first (so that any warm-up cost falls on it)."""
    torch.set_num_threads(1)
    venvs = {
        "NativeVecEnv + VecMonitor": lambda: VecMonitor(make_native_vec_env(NUM_ENVS, seed=0)),
        "DummyVecEnv of Monitor(single env)": lambda: make_vec_env(
            mecanum_gym.ENV_ID, n_envs=NUM_ENVS, seed=0
        ),
    }
    results = {}
    for label, build in venvs.items():
        results[label] = train(build(), n_steps, rollouts)
        overall, rollout = results[label]
        report.line(f"PPO, {NUM_ENVS} envs, {label}", f"{overall:.0f} env-steps/s overall")
        report.line("  rollout phase only", rollout.format(" env-steps/s", 3).replace("reps", "rollouts"))
    (native, native_rollout), (dummy, dummy_rollout) = results.values()
    report.line(
        "ratio NativeVecEnv / DummyVecEnv",
        f"{native / dummy:.2f}x overall, {native_rollout.median / dummy_rollout.median:.2f}x in rollouts",
    )
    report.line("run", f"n_steps {n_steps}, {rollouts} rollouts, {n_steps * NUM_ENVS * rollouts} steps each")
