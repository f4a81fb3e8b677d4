"""``MecanumTrack-v0``: trajectory tracking with a four-Mecanum-wheel robot."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from mecanum_gym.envs.arguments import check_real_dtype, split_kwargs
from mecanum_gym.envs.interface import ControlInterface
from mecanum_gym.envs.observation import observation_space
from mecanum_gym.envs.simulator import BatchSimulator
from mecanum_gym.physics.layout import STATUS_OK
from mecanum_gym.scenario.scenarios import Scenario

__all__ = ["MecanumTrackEnv"]


class MecanumTrackEnv(ControlInterface, gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """## Description

    A four-Mecanum-wheel omnidirectional robot (Lagrangian wheel dynamics of eqs. (5)-(11) of
    "Design of Adaptive Sliding Mode Controller for Four-Mecanum Wheel Mobile Robot", 2018) must
    follow a reference trajectory in the plane, despite a true plant that differs from the nominal
    model and external torque disturbances on the wheels. The agent sets the four wheel torques.

    The true plant is ``M qddot + D qdot = u - tau_d``, with ``M`` derived from the kinetic energy;
    the pose follows ``pdot = Rot(phi) F qdot``. It is integrated with RK4 under a zero-order hold
    on the torque (``physics_substeps`` steps per control period).

    Real-robot effects (actuation delay and lag, the motor's torque-speed line, dry friction,
    sensor latency, encoder quantization) are scenario data too (``actuator`` and ``sensors``), all
    off by default; the docs' page "Real-robot effects" has their equations.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: the torque on wheels 1 to 4 divided by the scenario's
    ``torque_limit`` (N m). Finite actions outside ``[-1, 1]`` are clipped; a wrong shape, NaN or
    infinity raises ``ValueError``.

    ## Observation Space

    ``Box((15,), float32)``; errors are reference minus measured, world frame: the pose error
    (x, y, heading), cos and sin of the measured heading, the reference velocity and acceleration
    (feed-forward) and the measured wheel speeds times 0.05. ``mecanum_gym.envs.observation`` has the
    table of the entries (``OBSERVATION_ENTRIES``) and their bounds (``observation_space``); the
    docs' page "The environment" shows it. ``f32max``, the bound of the unbounded entries, is the
    largest float32, so that every entry, clipped to its bounds, is a finite float32. The
    reference entries are those at the time of the observation; sensor noise, if the scenario has
    any, is on the measured pose and wheel speeds. ``mecanum_gym.envs.observation.decode`` returns the
    entries in physical units.

    ## Rewards

    ``r = exp(-(e_p / sigma_p)^2 - (e_phi / sigma_phi)^2) - c_u mean(a^2) - c_du mean((a - a_prev)^2)``
    with ``e_p`` the true position error (m), ``e_phi`` the heading error (rad) and ``a`` the clipped
    action. Defaults: ``sigma_p = 0.1`` m, ``sigma_phi = 0.1`` rad, ``c_u = 0.05``, ``c_du = 0``.
    The tracking term is in ``(0, 1]``, so leaving the error bound early loses reward.

    ## Starting State

    At rest at the reference pose at ``t = 0`` plus the scenario's ``initial_offset`` plus a
    uniform draw in ``+-initial_offset_range`` (``paper``: the offset ``(0, -1, 0)`` from the
    reference ``(0, 2, 0)``, so the robot starts at ``(0, 1, 0)``, 1 m inside the circle). The
    true robot, the trajectory's and the disturbances' random parts are drawn at each reset from
    ``np_random``. ``reset(options=...)`` accepts ``initial_pose`` (x, y, phi) and ``robot`` (a
    mapping of true parameter values, e.g. ``{"mass": 130}``) to override the draws.

    ## Episode End

    - Truncation: at the scenario's ``duration`` (``paper``: 30 s, 3000 steps at 10 ms).
    - Termination: the true position error exceeds ``error_bound`` (3 m), or the state stops being
      finite (the last finite state is kept); ``info["termination_reason"]`` says which.

    The registration sets ``max_episode_steps=3000``, the length of the default episode, so
    ``gym.make`` adds a ``TimeLimit`` of 3000 steps (and ``TimeAwareObservation`` works) while the
    env truncates at ``duration / control_period`` steps by itself: the earlier of the two ends the
    episode. A shorter episode (``duration=15``) ends by the env's own truncation; for a longer one
    (``control_period=0.001`` gives 30000 steps) pass ``max_episode_steps`` to ``gym.make`` (or
    ``-1`` for no ``TimeLimit``). The vector env takes ``max_episode_steps`` the same way.

    ``step()`` before the first ``reset()`` raises ``gymnasium.error.ResetNeeded``; ``step()`` after
    the episode ended warns once and goes on simulating (undefined behaviour, as in Gymnasium).

    ## Info

    At reset and every step, physical units, float64: the true pose and the reference, wheel speeds,
    the commanded torque (after saturation) and the torque at the wheels, the disturbance, and the
    body's velocity, slip and traction forces. ``mecanum_gym.envs.info.INFO_FIELDS`` is the table of
    its keys (the docs' page "The environment" shows it); ``termination_reason`` is added when an
    episode terminates.

    ## Arguments

    | Argument               | Default    | Meaning                                              |
    |------------------------|------------|------------------------------------------------------|
    | scenario               | "paper"    | preset name, mapping or ``Scenario``                 |
    | control_period         | 0.01       | s between actions, >= 1e-5 (*)                       |
    | physics_substeps       | 1          | RK4 steps per control period, step >= 1e-6 s (*)     |
    | error_bound            | 3.0        | m, termination bound                                 |
    | reward_position_scale  | 0.1        | ``sigma_p``, m                                       |
    | reward_heading_scale   | 0.1        | ``sigma_phi``, rad                                   |
    | reward_effort_weight   | 0.05       | ``c_u``                                              |
    | reward_rate_weight     | 0.0        | ``c_du``                                             |
    | render_mode            | None       | ``"rgb_array"`` or ``"human"`` (pygame, see below)   |

    (*) ``mecanum_gym.envs.simulator.SimulationConfig`` says why: below 1e-5 s no drive updates a torque
    and the integrator is checked no finer; below a 1e-6 s physics step RK4's error is under float64
    round-off. The upper bound is RK4's stability for the scenario's robots.

    Any field of ``mecanum_gym.Scenario`` (``trajectory``, ``disturbances``, ``uncertainty``,
    ``sensor_noise``, ``actuator``, ``sensors``, ``robot``, ``torque_limit``, ``duration``,
    ``initial_offset``, ``initial_offset_range``) may be given too and replaces the preset's:

    ```python
    import gymnasium as gym
    import mecanum_gym
    env = gym.make("MecanumTrack-v0", scenario="paper", trajectory="figure_eight",
                   uncertainty={"mass": 1.5}, control_period=0.001, max_episode_steps=30_000)
    env = gym.make("MecanumTrack-v0", actuator={"delay": 0.02, "time_constant": [0.01, 0.05]},
                   sensors={"encoder_counts": 1024})
    ```

    Rendering uses pygame (the extra ``render``: ``pip install "mecanum-track[render]"``), as
    Gymnasium's classic-control envs do: ``"rgb_array"`` returns a ``(400, 400, 3)`` uint8 top
    view and needs no display; ``"human"`` shows it in a window at ``metadata["render_fps"]``
    and, where pygame cannot open a window, raises ``pygame.error`` naming the ways out.
    ``mecanum_gym.envs.rendering`` describes the picture.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(
        self,
        scenario: str | dict[str, Any] | Scenario = "paper",
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        self.scenario, self.config = split_kwargs(scenario, kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.sim = BatchSimulator(self.scenario, self.config, 1)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_space = observation_space(self.config.error_bound)  # type: ignore[assignment]
        self.metadata = {
            **self.metadata,
            "render_fps": round(min(50.0, 1.0 / self.config.control_period)),
        }
        self._renderer: Any = None
        self._has_reset = False
        self._steps_past_end: int | None = None  # None while the episode runs

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        self.sim.load([0], [self.scenario.draw(self.np_random, options)])
        self._has_reset = True
        self._steps_past_end = None
        info = self.sim.info(0)
        if self.render_mode is not None:
            if self._renderer is None:
                from mecanum_gym.envs.rendering import Renderer

                self._renderer = Renderer(self.scenario, self.config)
            self._renderer.reset(info)
        if self.render_mode == "human":
            self.render()
        return self.sim.obs[0].copy(), info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        if not self._has_reset:
            raise gym.error.ResetNeeded("Cannot call env.step() before calling env.reset()")
        action = np.asarray(action)
        if action.shape != (4,):
            raise ValueError(
                f"action must have shape (4,) (four normalised wheel torques), got {action.shape}"
            )
        check_real_dtype(action, "action")
        sim = self.sim
        sim.step(action[None])
        batch = sim.batch
        terminated = batch.status[0].item() != STATUS_OK
        truncated = batch.steps[0].item() >= sim.max_steps
        self._count_steps_past_end(terminated or truncated)
        info = sim.info(0)
        if self._renderer is not None:
            self._renderer.record(info)
        if self.render_mode == "human":
            self.render()
        return batch.obs[0].copy(), batch.reward[0].item(), terminated, truncated, info

    def _count_steps_past_end(self, ended: bool) -> None:
        """Warn at the first step after the episode ended (as Gymnasium's classic-control envs do)."""
        if self._steps_past_end is not None:
            if self._steps_past_end == 0:
                gym.logger.warn(
                    "step() was called after the episode ended (terminated or truncated was True); "
                    "call reset() to start a new episode: further steps are undefined behaviour"
                )
            self._steps_past_end += 1
        elif ended:
            self._steps_past_end = 0

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; "
                'use gym.make("MecanumTrack-v0", render_mode="rgb_array")'
            )
            return None
        if self._renderer is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        if self.render_mode == "human":
            self._renderer.show(self.metadata["render_fps"])
            return None
        return self._renderer.frame()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
