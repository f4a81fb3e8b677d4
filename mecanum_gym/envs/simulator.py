"""The batched simulator shared by the single env and the vector env.

:class:`BatchSimulator` owns the arrays of N robots and calls the compiled kernel on them. It knows
nothing of Gymnasium: the env is a batch of one, the vector env a batch of N, and both delegate
every physical computation here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mecanum_gym.envs.info import INFO_FIELDS
from mecanum_gym.physics import kernel, layout
from mecanum_gym.physics.jit import compiled
from mecanum_gym.scenario.actuator import Actuator
from mecanum_gym.scenario.plant import (
    encode_body,
    encode_contact,
    encode_plant,
    friction_rate,
    lag_rate,
    line_rate,
    whole_periods,
)
from mecanum_gym.scenario.plant_cache import PlantRowCache
from mecanum_gym.scenario.robot import RobotParams
from mecanum_gym.scenario.scenarios import EpisodeDraw, Scenario
from mecanum_gym.specs import Checked, check_int, checked, real, whole

__all__ = [
    "EULER_STABILITY_LIMIT",
    "MIN_CONTROL_PERIOD",
    "MIN_PHYSICS_STEP",
    "RK4_STABILITY_LIMIT",
    "TERMINATION_REASONS",
    "BatchSimulator",
    "SimulationConfig",
]

#: Where the real negative axis leaves the stability region of classical RK4: ``|h lambda| < 2.785``.
RK4_STABILITY_LIMIT = 2.785

#: Where the real negative axis leaves the stability region of explicit Euler and of the explicit
#: midpoint rule (the slip model's explicit part): ``|h lambda| < 2``.
EULER_STABILITY_LIMIT = 2.0

#: The shortest control period, s: 100 kHz, beyond any drive's torque loop, and the finest step at
#: which the integrator is checked (``tests/test_integrator.py``); 30 s are then 3 million steps.
MIN_CONTROL_PERIOD = 1e-5

#: The shortest RK4 step, s. At 1e-6 s, ``|h lambda|`` of a wheel mode that decays at up to 1000 1/s
#: (70 times the paper robot's) is 1e-3, where RK4's error per step (``|h lambda|^5 / 120``) is
#: below float64 round-off: more substeps only cost time.
MIN_PHYSICS_STEP = 1e-6

#: The kernel's code (``P_DYNAMICS``) of each body model (:attr:`Scenario.body_model`).
BODY_MODELS = {
    "paper": layout.DYNAMICS_PAPER,
    "newton_euler": layout.DYNAMICS_NEWTON_EULER,
    "traction": layout.DYNAMICS_TRACTION,
}

#: ``info["termination_reason"]`` for each terminating kernel status.
TERMINATION_REASONS = {
    layout.STATUS_ERROR_BOUND: "error_bound",
    layout.STATUS_NON_FINITE: "non_finite_state",
}


#: The checks of the config's fields.
_POSITIVE = real(above=0.0)
_WEIGHT = real(at_least=0.0)
_SUBSTEPS = whole(at_least=1)


@dataclass(frozen=True)
class SimulationConfig(Checked):
    """How the scenario is simulated and scored.

    :param control_period: time between two actions, s (the torque is held in between). The
        default, 10 ms, is the period of a typical embedded wheel-speed loop and gives RL agents
        episodes of 3000 decisions for the paper's 30 s; use 0.001 for a 1 kHz loop closest to the
        paper's continuous-time runs. At least :data:`MIN_CONTROL_PERIOD` (1e-5 s); at most what
        RK4 integrates stably (checked with the robot, see :class:`BatchSimulator`).
    :param physics_substeps: RK4 steps per control period. The default, 1, keeps a whole
        ``paper`` episode within 1e-6 m of a solution with 1e-5 s physics steps (see
        ``tests/test_integrator.py``); the fastest wheel mode of the paper robot decays at
        14 1/s, far inside RK4's stability region at 10 ms. At most as many as keep the physics
        step ``control_period / physics_substeps`` at or above :data:`MIN_PHYSICS_STEP` (1e-6 s).
        With ``traction`` each physics step is cut into ``slip_substeps`` steps of the slip model,
        which must be at least :data:`MIN_PHYSICS_STEP` too (checked with the scenario).
    :param error_bound: the episode terminates when the position error exceeds it, m.
    :param reward_position_scale: ``sigma_p`` of the reward, m.
    :param reward_heading_scale: ``sigma_phi`` of the reward, rad.
    :param reward_effort_weight: ``c_u``, weight of the mean squared normalised torque.
    :param reward_rate_weight: ``c_du``, weight of the mean squared change of normalised torque.
    :param slip_substeps: steps of the slip model per physics step, each the implicit-explicit
        midpoint rule (second order, :mod:`mecanum_gym.physics.traction`); unused by the rigid models.
        The default, 4 (2.5 ms steps at the default period), keeps SMC and NNASMC on ``slippery``
        in the slip limit cycle they settle in with 64 (the docs' page "Physics" has the
        figures); ``mecanum-benchmarks-traction`` measures the accuracy and cost of each count.
    """

    control_period: float = checked(0.01, _POSITIVE)
    physics_substeps: int = checked(1, _SUBSTEPS)
    error_bound: float = checked(3.0, _POSITIVE)
    reward_position_scale: float = checked(0.1, _POSITIVE)
    reward_heading_scale: float = checked(0.1, _POSITIVE)
    reward_effort_weight: float = checked(0.05, _WEIGHT)
    reward_rate_weight: float = checked(0.0, _WEIGHT)
    slip_substeps: int = checked(4, _SUBSTEPS)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.control_period < MIN_CONTROL_PERIOD:
            raise ValueError(
                f"control_period must be >= {MIN_CONTROL_PERIOD} s (100 kHz, the finest period the "
                f"integrator is checked at), got {self.control_period!r}"
            )
        most = math.floor(self.control_period / MIN_PHYSICS_STEP * (1.0 + 1e-12))  # not a rounding miss
        if self.physics_substeps > most:
            raise ValueError(
                f"physics_substeps={self.physics_substeps} makes the physics step "
                f"{self.physics_step:.6g} s; it must be >= {MIN_PHYSICS_STEP} s, below which RK4's "
                f"error is under float64 round-off (at most {most} substeps at control_period="
                f"{self.control_period})"
            )

    @property
    def physics_step(self) -> float:
        """The RK4 step, s."""
        return self.control_period / self.physics_substeps


#: :data:`TERMINATION_REASONS` indexed by status (None: not terminated).
_REASON_OF_STATUS = np.array(
    [TERMINATION_REASONS.get(status) for status in range(max(TERMINATION_REASONS) + 1)], dtype=object
)

#: The arrays of :class:`~mecanum_gym.physics.kernel.Batch` whose rows start an episode at zero.
_CLEARED_AT_START = (
    "state",
    "steps",
    "reward",
    "torque_command",
    "torque",
    "mean_dist",
    "mean_windowed",
    "saturated",
    "delay_line",
    "encoder_count",
    "wheel_slip",
    "traction_force",
)


def _check_kinds(draw: EpisodeDraw) -> None:
    """Refuse rows of a kind the kernel cannot evaluate (it raises too, but not inside a parallel loop)."""
    if int(draw.trajectory[0]) not in layout.TRAJ_KINDS:
        raise ValueError(f"trajectory row of unknown kind {draw.trajectory[0]!r}; known: {layout.TRAJ_KINDS}")
    for kind in draw.disturbances[:, 0]:
        if int(kind) not in layout.DIST_KINDS:
            raise ValueError(f"disturbance row of unknown kind {kind!r}; known: {layout.DIST_KINDS}")


class BatchSimulator:
    """N robots of one scenario, stepped together by the compiled kernel.

    :param scenario: what is simulated (each row gets its own draw of it).
    :param config: how it is simulated and scored.
    :param num_rows: the batch size N.
    :raises ValueError: a configuration that RK4 cannot integrate stably for some robot of the
        scenario's uncertainty box (with its actuator's shortest lag and torque-speed line), a
        delay or latency that is not a whole number of control periods, or an episode shorter
        than one control period.
    """

    def __init__(self, scenario: Scenario, config: SimulationConfig, num_rows: int) -> None:
        n = check_int(num_rows, "the number of robots", at_least=1)
        self.scenario = scenario
        self.config = config
        self.num_rows = n
        self.max_steps = round(scenario.duration / config.control_period)
        if self.max_steps < 1:
            raise ValueError(
                f"duration {scenario.duration} s is shorter than one control period {config.control_period} s"
            )
        slip_step = config.physics_step / config.slip_substeps
        if scenario.body_model == "traction" and slip_step < MIN_PHYSICS_STEP * (1.0 - 1e-12):
            raise ValueError(
                f"slip_substeps={config.slip_substeps} makes the slip model's step {slip_step:.6g} s; "
                f"it must be >= {MIN_PHYSICS_STEP} s"
            )
        for robot in scenario.uncertainty.corners(scenario.robot):
            self._check_stable(robot, scenario.actuator)
        dt = config.control_period
        _, max_delay = whole_periods(scenario.actuator.delay, dt, "actuator.delay")
        _, max_latency = whole_periods(scenario.sensors.latency, dt, "sensors.latency")
        config_row = np.zeros(layout.CFG_SIZE)
        config_row[layout.CFG_DT] = config.control_period
        config_row[layout.CFG_SUBSTEPS] = config.physics_substeps
        config_row[layout.CFG_TORQUE_LIMIT] = scenario.torque_limit
        config_row[layout.CFG_ERROR_BOUND] = config.error_bound
        config_row[layout.CFG_POSITION_SCALE] = config.reward_position_scale
        config_row[layout.CFG_HEADING_SCALE] = config.reward_heading_scale
        config_row[layout.CFG_EFFORT_WEIGHT] = config.reward_effort_weight
        config_row[layout.CFG_RATE_WEIGHT] = config.reward_rate_weight
        config_row[layout.CFG_NOISE_POSITION] = scenario.sensor_noise.position
        config_row[layout.CFG_NOISE_HEADING] = scenario.sensor_noise.heading
        config_row[layout.CFG_NOISE_WHEEL] = scenario.sensor_noise.wheel_speed
        config_row[layout.CFG_SLIP_SUBSTEPS] = config.slip_substeps
        k = max(1, len(scenario.disturbances))
        self.batch = kernel.Batch(
            config=config_row,
            state=np.zeros((n, layout.STATE_SIZE)),
            steps=np.zeros(n, dtype=np.int64),
            plant=np.zeros((n, layout.PLANT_COLS)),
            traj=np.zeros((n, layout.TRAJ_COLS)),
            dist=np.zeros((n, k, layout.DIST_COLS)),
            keys=np.zeros(n, dtype=np.uint64),
            obs=np.zeros((n, layout.OBS_SIZE), dtype=np.float32),
            reward=np.zeros(n),
            status=np.zeros(n, dtype=np.int64),
            ref_pose=np.zeros((n, 3)),
            torque_command=np.zeros((n, layout.NUM_WHEELS)),
            torque=np.zeros((n, layout.NUM_WHEELS)),
            mean_dist=np.zeros((n, layout.NUM_WHEELS)),
            mean_windowed=np.zeros((n, layout.NUM_WHEELS)),
            saturated=np.zeros(n, dtype=bool),
            delay_line=np.zeros((n, max_delay + 1, layout.NUM_WHEELS)),
            history=np.zeros((n, max_latency + 1, layout.MEASUREMENT_SIZE)),
            encoder_count=np.zeros((n, layout.NUM_WHEELS)),
            wheel_slip=np.zeros((n, layout.NUM_WHEELS)),
            traction_force=np.zeros((n, layout.NUM_WHEELS)),
        )
        #: What each row's episode drew (its true robot, actuator, sensors...), None before its first.
        self.draws: list[EpisodeDraw | None] = [None] * n
        self._plant_rows = PlantRowCache()
        self.all_rows = np.ones(n, dtype=bool)
        # The kernel reads the action and the mask of active rows from these, so that its
        # arguments keep their types and its compiled code is called directly (see _kernels).
        self._action = np.zeros((n, layout.NUM_WHEELS))
        self._active = np.zeros(n, dtype=bool)
        self._compiled: tuple[Callable[..., int], Callable[..., None]] | None = None
        self._info_rows: dict[int, list[tuple[str, NDArray[Any], bool]]] = {}

    def __getstate__(self) -> dict[str, Any]:
        """The arrays and settings, without the compiled kernels and the row views (made again on use)."""
        return {**self.__dict__, "_compiled": None, "_info_rows": {}}

    @property
    def robots(self) -> list[RobotParams | None]:
        """The true robot of each row's episode, None before its first."""
        return [None if draw is None else draw.robot for draw in self.draws]

    def _kernels(self) -> tuple[Callable[..., int], Callable[..., None]]:
        """The compiled :func:`~mecanum_gym.physics.kernel.first_bad_action` and step for this batch's arrays.

        The step is called as ``step(rows, action, batch)``: the parallel kernel for a batch of
        :data:`~mecanum_gym.physics.kernel.PARALLEL_MIN_ROWS` rows or more, else the serial one over
        every row.
        """
        if self._compiled is None:
            b, rows, action = self.batch, self.all_rows, self._action
            step: Callable[..., None]
            if self.num_rows >= kernel.PARALLEL_MIN_ROWS:
                step = compiled(kernel.step_batch_parallel, rows, action, b)
            else:
                serial = compiled(kernel.step_rows, 0, self.num_rows, rows, action, b)
                step = partial(serial, 0, self.num_rows)
            self._compiled = compiled(kernel.first_bad_action, rows, action), step
        return self._compiled

    @property
    def state(self) -> NDArray[np.float64]:
        """``(N, STATE_SIZE)`` true states (layout ``S_*`` of :mod:`mecanum_gym.physics.layout`)."""
        return self.batch.state

    @property
    def obs(self) -> NDArray[np.float32]:
        """``(N, OBS_SIZE)`` observations of the last reset or step."""
        return self.batch.obs

    @property
    def reward(self) -> NDArray[np.float64]:
        """``(N,)`` rewards of the last step."""
        return self.batch.reward

    def _check_stable(self, robot: RobotParams, actuator: Actuator) -> None:
        """Refuse a step outside the stability region of its method for the fastest decay of the plant.

        RK4 for the rigid models; for the slip model the explicit part of its midpoint step, where
        each wheel is free (inertia ``I_w``; the stiff contact is implicit, stable at any step).
        """
        h = self.config.physics_step
        limit, method = RK4_STABILITY_LIMIT, "RK4"
        free = self.scenario.body_model == "traction"
        if free:
            h /= self.config.slip_substeps
            limit, method = EULER_STABILITY_LIMIT, "the slip model's explicit midpoint step"
        rates = {
            "the fastest wheel mode decays": friction_rate(robot),
            "the torque-speed line damps the wheels": line_rate(robot, actuator, self.scenario.torque_limit),
            "the actuator lag decays (1 / time_constant)": lag_rate(actuator),
        }
        what, rate = max(rates.items(), key=lambda item: item[1])
        if math.isinf(rate):
            raise ValueError(
                f"actuator.time_constant {actuator.time_constant!r} draws lags arbitrarily close to 0, "
                f"which {method} cannot integrate; give a range whose low end is 0 only if it is all 0, "
                f"or at least {h / limit:.4g} s for this step"
            )
        if h * rate >= limit:
            largest = limit / rate
            substeps = math.ceil(self.config.control_period / largest * (1.0 + 1e-12))
            if free:
                raise ValueError(
                    f"slip-model step {h:.4g} s (control_period / physics_substeps / slip_substeps) "
                    f"cannot be integrated stably: {what} at {rate:.4g} 1/s on a free wheel and "
                    f"{method} needs step * rate < {limit}; use a step below {largest:.4g} s "
                    f"(physics_substeps * slip_substeps >= {substeps})"
                )
            raise ValueError(
                f"physics step {h:.4g} s (control_period / physics_substeps) cannot be integrated "
                f"stably: {what} at {rate:.4g} 1/s and RK4 needs step * rate < {RK4_STABILITY_LIMIT}; "
                f"use a physics step below {largest:.4g} s (physics_substeps >= {substeps})"
            )

    def load(self, rows: Sequence[int] | NDArray[np.integer], draws: Sequence[EpisodeDraw]) -> None:
        """Start new episodes on ``rows`` from ``draws`` (robot at rest at the drawn pose).

        Every draw is checked before any row changes. Plant rows are made once per distinct plant
        (:class:`~mecanum_gym.scenario.plant_cache.PlantRowCache`), and each array is written for all
        rows at once.

        :raises ValueError: a draw whose disturbance table does not fit the scenario, of an
            unknown trajectory or disturbance kind, or whose robot RK4 cannot integrate stably.
        """
        if len(rows) != len(draws):
            raise ValueError(f"{len(rows)} rows but {len(draws)} episode draws")
        b = self.batch
        plants = []
        for draw in draws:
            if draw.disturbances.shape != b.dist.shape[1:]:
                raise ValueError("episode draw does not match the scenario's disturbance table")
            _check_kinds(draw)
            plants.append(self._plant_rows.row(draw, self._plant_row))
        index = np.asarray(rows, dtype=np.int64)
        for name in _CLEARED_AT_START:
            getattr(b, name)[index] = 0
        b.status[index] = layout.STATUS_OK
        b.state[index, layout.S_POSE : layout.S_POSE + 3] = [draw.initial_pose for draw in draws]
        b.plant[index] = plants
        b.traj[index] = [draw.trajectory for draw in draws]
        b.dist[index] = [draw.disturbances for draw in draws]
        b.keys[index] = [draw.noise_key for draw in draws]
        for i, draw in zip(index.tolist(), draws, strict=True):
            self.draws[i] = draw
            if draw.traction is not None:  # the floor of this episode
                encode_contact(b.plant[i], *draw.traction)
        kernel.reset_rows(index, b)

    def _plant_row(self, draw: EpisodeDraw) -> NDArray[np.float64]:
        """The plant row of ``draw`` but the contact's entries, from its robot, actuator and sensors alone.

        Those are what :func:`~mecanum_gym.scenario.plant_cache.plant_key` reads: a row is kept by them.

        :raises ValueError: a robot or actuator RK4 cannot integrate stably at this config.
        """
        self._check_stable(draw.robot, draw.actuator)
        row = encode_plant(
            draw.robot, draw.actuator, draw.sensors, self.scenario.torque_limit, self.config.control_period
        )
        row[layout.P_DYNAMICS] = BODY_MODELS[self.scenario.body_model]
        encode_body(draw.robot, row)
        return row

    def step(self, action: NDArray[np.floating], active: NDArray[np.bool_] | None = None) -> None:
        """Advance the ``active`` rows (default all) by one control period.

        :param action: ``(N, 4)`` normalised torques.
        :raises ValueError: wrong shape, or a NaN or infinite entry in an active row (then no
            row is changed).
        """
        size = layout.ACTION_SIZE
        if action.shape != (self.num_rows, size):
            raise ValueError(
                f"action must have shape {(self.num_rows, size) if self.num_rows > 1 else (size,)} "
                f"(four normalised wheel torques), got {action.shape}"
            )
        first_bad_action, step = self._kernels()
        self._action[...] = action
        rows = self.all_rows
        if active is not None:
            rows = self._active
            rows[...] = active
        bad = first_bad_action(rows, self._action)
        if bad >= 0:
            where = f" in row {bad}" if self.num_rows > 1 else ""
            raise ValueError(f"action must be finite, got {action[bad].tolist()}{where}")
        step(rows, self._action, self.batch)

    @property
    def terminated(self) -> NDArray[np.bool_]:
        """Rows whose episode ended by leaving the error bound or a non-finite state."""
        return self.batch.status != layout.STATUS_OK

    @property
    def truncated(self) -> NDArray[np.bool_]:
        """Rows that reached the scenario's duration."""
        return self.batch.steps >= self.max_steps

    def info_arrays(self) -> dict[str, NDArray[Any]]:
        """Every entry of :data:`~mecanum_gym.envs.info.INFO_FIELDS` for all rows, ``(N, ...)`` views."""
        b = self.batch
        values = {
            "time": b.steps * self.config.control_period,
            "pose": b.state[:, layout.S_POSE : layout.S_POSE + 3],
            "reference": b.ref_pose,
            "wheel_speeds": b.state[:, layout.S_WHEEL_SPEED : layout.S_WHEEL_SPEED + layout.NUM_WHEELS],
            "torque_command": b.torque_command,
            "torque": b.torque,
            "disturbance": b.mean_dist,
            "windowed_disturbance": b.mean_windowed,
            "saturated": b.saturated,
            "body_velocity": b.state[:, layout.S_BODY_VELOCITY : layout.S_BODY_VELOCITY + 3],
            "wheel_slip": b.wheel_slip,
            "traction_force": b.traction_force,
        }
        return {key: values[key] for key in INFO_FIELDS}

    def termination_reason(self, i: int) -> str | None:
        """Why row ``i``'s episode terminated, or None."""
        return TERMINATION_REASONS.get(int(self.batch.status[i]))

    def termination_reasons(self, rows: NDArray[np.bool_]) -> NDArray[np.object_]:
        """``(N,)`` :meth:`termination_reason` of each of ``rows``, None in the other rows."""
        reasons = np.full(self.num_rows, None, dtype=object)
        reasons[rows] = _REASON_OF_STATUS[self.batch.status[rows]]
        return reasons

    def info(self, i: int) -> dict[str, Any]:
        """``info`` of row ``i`` in physical units (float64 copies, Python scalars)."""
        rows = self._info_rows.get(i)
        if rows is None:
            # row i of each entry read from the batch (a view; a scalar's whole array), made once
            rows = self._info_rows[i] = [
                (key, value if field.shape == () else value[i], field.shape == ())
                for (key, field), value in zip(INFO_FIELDS.items(), self.info_arrays().values(), strict=True)
                if key != "time"
            ]
        info: dict[str, Any] = {"time": self.batch.steps[i].item() * self.config.control_period}
        for key, value, scalar in rows:
            info[key] = value[i].item() if scalar else value.copy()
        reason = self.termination_reason(i)
        if reason is not None:
            info["termination_reason"] = reason
        return info
