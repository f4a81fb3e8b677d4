"""The compiled step: one control period of a batch of robots, with observation and reward.

Each function works on arrays whose leading axis is the batch (one row per robot), carried as one
:class:`Batch`. The single env is a batch of one and the vector env a batch of N; both call the
functions here, nothing else steps the robot. The physics is elsewhere: the derivative in
:mod:`mecanum_gym.physics.dynamics`, the integrator in :mod:`mecanum_gym.physics.integrator`, the
reference and the disturbances in :mod:`mecanum_gym.physics.trajectories` and
:mod:`mecanum_gym.physics.disturbances`; where each number lives in :mod:`mecanum_gym.physics.layout`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from mecanum_gym.physics.actuator import delayed_command
from mecanum_gym.physics.disturbances import held_noise
from mecanum_gym.physics.integrator import WORK_COLS, WORK_ROWS, integrate_control_period
from mecanum_gym.physics.jit import borrowed, jitted, njit
from mecanum_gym.physics.layout import (
    CFG_DT,
    CFG_EFFORT_WEIGHT,
    CFG_ERROR_BOUND,
    CFG_HEADING_SCALE,
    CFG_NOISE_HEADING,
    CFG_NOISE_POSITION,
    CFG_NOISE_WHEEL,
    CFG_POSITION_SCALE,
    CFG_RATE_WEIGHT,
    CFG_SLIP_SUBSTEPS,
    CFG_SUBSTEPS,
    CFG_TORQUE_LIMIT,
    FLOAT32_MAX,
    M_POSE,
    M_WHEEL_SPEED,
    NUM_WHEELS,
    OBS_COS_PHI,
    OBS_ERR_PHI,
    OBS_ERR_X,
    OBS_ERR_Y,
    OBS_REF_VELOCITY,
    OBS_SIN_PHI,
    OBS_WHEEL_SPEED,
    P_NO_LOAD_SPEED,
    P_TIME_CONSTANT,
    S_GROUND_IMPULSE,
    S_IMPULSE,
    S_PHI,
    S_X,
    S_Y,
    STATE_SIZE,
    STATUS_ERROR_BOUND,
    STATUS_NON_FINITE,
    STATUS_OK,
    WHEEL_SPEED_SCALE,
)
from mecanum_gym.physics.noise import counter_normal
from mecanum_gym.physics.sensors import measure, observed_step
from mecanum_gym.physics.traction import slip_velocity
from mecanum_gym.physics.trajectories import reference

_CHANNEL_SENSOR = 1000


class Batch(NamedTuple):
    """The arrays of N robots, one row each, as the kernel reads and writes them.

    :param config: ``(CFG_SIZE,)`` float64, shared by all rows (layout ``CFG_*``).
    :param state: ``(N, STATE_SIZE)`` float64 (layout ``S_*``).
    :param steps: ``(N,)`` int64, control steps since the reset.
    :param plant: ``(N, PLANT_COLS)`` float64, the true plant (layout ``P_*``).
    :param traj: ``(N, TRAJ_COLS)`` float64, the reference trajectory.
    :param dist: ``(N, K, DIST_COLS)`` float64, the disturbance terms.
    :param keys: ``(N,)`` uint64, keys of the in-episode random draws.
    :param obs: ``(N, OBS_SIZE)`` float32, the observation.
    :param reward: ``(N,)`` float64, the reward of the last step.
    :param status: ``(N,)`` int64, ``STATUS_*`` of the last step.
    :param ref_pose: ``(N, 3)`` float64, the reference pose at the observation.
    :param torque_command: ``(N, 4)`` float64, the torque commanded at the last step (after
        saturation), N m.
    :param torque: ``(N, 4)`` float64, the mean motor torque at the wheels over the last step, N m.
    :param mean_dist: ``(N, 4)`` float64, the mean disturbance torque over the last step, N m.
    :param mean_windowed: ``(N, 4)`` float64, the same of the deterministic disturbance terms.
    :param saturated: ``(N,)`` bool, whether the last action was clipped.
    :param delay_line: ``(N, D + 1, 4)`` float64, the last commands (``D``: the longest delay).
    :param history: ``(N, H + 1, MEASUREMENT_SIZE)`` float64, the last measurements (``H``: the
        longest latency; layout ``M_*``).
    :param encoder_count: ``(N, 4)`` float64, the encoders' counts at the last step.
    :param wheel_slip: ``(N, 4)`` float64, the slip velocity along each roller axis, m/s.
    :param traction_force: ``(N, 4)`` float64, the mean force of the ground along each roller axis
        over the last step, N.
    """

    config: np.ndarray
    state: np.ndarray
    steps: np.ndarray
    plant: np.ndarray
    traj: np.ndarray
    dist: np.ndarray
    keys: np.ndarray
    obs: np.ndarray
    reward: np.ndarray
    status: np.ndarray
    ref_pose: np.ndarray
    torque_command: np.ndarray
    torque: np.ndarray
    mean_dist: np.ndarray
    mean_windowed: np.ndarray
    saturated: np.ndarray
    delay_line: np.ndarray
    history: np.ndarray
    encoder_count: np.ndarray
    wheel_slip: np.ndarray
    traction_force: np.ndarray


@jitted
def wrap_angle(a: float) -> float:
    """Wrap an angle to ``[-pi, pi)``."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@jitted
def observe(
    s: np.ndarray,
    step: np.int64,
    traj: np.ndarray,
    key: np.uint64,
    config: np.ndarray,
    plant: np.ndarray,
    history: np.ndarray,
    obs: np.ndarray,
    ref_pose: np.ndarray,
    ref: np.ndarray,
) -> float:
    """Write one row's float32 observation at control step ``step``; return the position error (m).

    The reference entries are those of step ``step``; the measured ones come from the
    measurement of :func:`~mecanum_gym.physics.sensors.observed_step` in ``history``, with the sensor
    noise (from ``config``) of that step. ``ref_pose`` receives the reference pose; ``ref`` (9
    values) is scratch space. The returned error is the true, current one.
    """
    t = step * config[CFG_DT]
    reference(traj, t, ref)
    seen = observed_step(step, plant)
    m = history[seen % history.shape[0]]
    ex, ey = ref[0] - m[M_POSE], ref[1] - m[M_POSE + 1]
    ephi = wrap_angle(ref[2] - m[M_POSE + 2])
    sp, sh, sw = config[CFG_NOISE_POSITION], config[CFG_NOISE_HEADING], config[CFG_NOISE_WHEEL]
    c = _CHANNEL_SENSOR
    phi_meas = m[M_POSE + 2]
    if sp > 0.0:
        ex -= sp * counter_normal(key, seen, c)
        ey -= sp * counter_normal(key, seen, c + 1)
    if sh > 0.0:
        noise_phi = sh * counter_normal(key, seen, c + 2)
        ephi = wrap_angle(ephi - noise_phi)
        phi_meas += noise_phi
    bound = config[CFG_ERROR_BOUND]
    obs[OBS_ERR_X] = min(max(ex, -bound), bound)
    obs[OBS_ERR_Y] = min(max(ey, -bound), bound)
    obs[OBS_ERR_PHI] = ephi
    obs[OBS_COS_PHI] = math.cos(phi_meas)
    obs[OBS_SIN_PHI] = math.sin(phi_meas)
    for i in range(6):  # the reference velocity and acceleration
        obs[OBS_REF_VELOCITY + i] = min(max(ref[3 + i], -FLOAT32_MAX), FLOAT32_MAX)
    for j in range(NUM_WHEELS):
        w = m[M_WHEEL_SPEED + j]
        if sw > 0.0:
            w += sw * counter_normal(key, seen, c + 3 + j)
        obs[OBS_WHEEL_SPEED + j] = min(max(w * WHEEL_SPEED_SCALE, -FLOAT32_MAX), FLOAT32_MAX)
    ref_pose[0], ref_pose[1], ref_pose[2] = ref[0], ref[1], ref[2]
    return math.sqrt((ref[0] - s[S_X]) ** 2 + (ref[1] - s[S_Y]) ** 2)


@jitted
def reset_rows(rows: np.ndarray, batch: Batch) -> None:
    """Take the first measurement of the listed rows and write their observation (at reset)."""
    ref = np.empty(9)
    dt = batch.config[CFG_DT]
    for i in rows:
        measure(batch.state[i], batch.steps[i], batch.plant[i], dt, batch.encoder_count[i], batch.history[i])
        observe(
            batch.state[i], batch.steps[i], batch.traj[i], batch.keys[i], batch.config, batch.plant[i],
            batch.history[i], batch.obs[i], batch.ref_pose[i], ref,
        )  # fmt: skip


@jitted
def first_bad_action(active: np.ndarray, action: np.ndarray) -> int:
    """The first active row with a non-finite action, or -1."""
    for i in range(action.shape[0]):
        if active[i]:
            for j in range(NUM_WHEELS):
                if not math.isfinite(action[i, j]):
                    return i
    return -1


@jitted
def tracking_reward(err: float, ephi: float, effort: float, rate: float, config: np.ndarray) -> float:
    """``exp(-(e_p / sigma_p)^2 - (e_phi / sigma_phi)^2) - c_u effort / 4 - c_du rate / 4``.

    ``effort`` and ``rate`` are the sums over the wheels of the squared normalised torque and of
    its squared change.
    """
    shaped = (err / config[CFG_POSITION_SCALE]) ** 2 + (ephi / config[CFG_HEADING_SCALE]) ** 2
    return (
        math.exp(-shaped)
        - config[CFG_EFFORT_WEIGHT] * effort / NUM_WHEELS
        - config[CFG_RATE_WEIGHT] * rate / NUM_WHEELS
    )


@jitted
def step_rows(lo: int, hi: int, active: np.ndarray, action: np.ndarray, batch: Batch) -> None:
    """Advance the active rows ``lo <= i < hi`` of ``batch`` by one control period, in place.

    The action (normalised torques, finite: see :func:`first_bad_action`) is clipped to
    ``[-1, 1]`` and scaled by the torque limit: the command, which passes the actuator's delay
    line and is held over the period. Writes the new state, measurement, observation, reward,
    status (``STATUS_*``), reference pose, command, mean wheel torque, mean disturbance and
    whether some torque was at the limit. A row whose state would stop being finite keeps its
    last finite state and gets ``STATUS_NON_FINITE``.
    """
    _step_rows(lo, hi, active, action, batch, np.empty((WORK_ROWS + 2, WORK_COLS)))


@jitted
def _step_rows(
    lo: int, hi: int, active: np.ndarray, action: np.ndarray, batch: Batch, scratch: np.ndarray
) -> None:
    """:func:`step_rows` with ``scratch``, ``(WORK_ROWS + 2, WORK_COLS)``: the integrator's rows, then ours.

    Every array is borrowed (:data:`~mecanum_gym.physics.jit.borrowed`) once, here, where the caller holds
    them all: the row views and the calls of the row loop then cost no reference counting.
    """
    b = borrowed
    config, state, steps, plants = b(batch.config), b(batch.state), b(batch.steps), b(batch.plant)
    trajs, dists, keys, obs = b(batch.traj), b(batch.dist), b(batch.keys), b(batch.obs)
    reward, status, ref_pose = b(batch.reward), b(batch.status), b(batch.ref_pose)
    command, torque, saturated = b(batch.torque_command), b(batch.torque), b(batch.saturated)
    mean_dist, mean_windowed, delay_line = b(batch.mean_dist), b(batch.mean_windowed), b(batch.delay_line)
    history, encoder_count = b(batch.history), b(batch.encoder_count)
    wheel_slip, traction_force = b(batch.wheel_slip), b(batch.traction_force)
    scratch = b(scratch)
    dt = config[CFG_DT]
    substeps = int(config[CFG_SUBSTEPS])
    limit = config[CFG_TORQUE_LIMIT]
    work = scratch[:WORK_ROWS]
    u, applied, noise = scratch[WORK_ROWS, :4], scratch[WORK_ROWS, 4:8], scratch[WORK_ROWS, 8:12]
    ref, saved = scratch[WORK_ROWS, 12:21], scratch[WORK_ROWS + 1, :STATE_SIZE]
    for i in range(lo, hi):
        if not active[i]:
            continue
        sat = False
        effort = 0.0
        rate = 0.0
        for j in range(NUM_WHEELS):
            a = action[i, j]
            if a >= 1.0 or a <= -1.0:
                sat = True
                a = 1.0 if a > 0.0 else -1.0
            effort += a * a
            rate += (a - command[i, j] / limit) ** 2
            u[j] = a * limit
        step = steps[i]
        plant, dist, key = plants[i], dists[i], keys[i]
        s = state[i]
        saved[:] = s
        delayed_command(delay_line[i], step, plant, u, applied)
        held_noise(dist, step * dt, key, step, noise)
        integrate_control_period(
            s,
            applied,
            step,
            dt,
            substeps,
            plant,
            dist,
            noise,
            mean_dist[i],
            mean_windowed[i],
            int(config[CFG_SLIP_SUBSTEPS]),
            work,
        )
        finite = True
        for k in range(STATE_SIZE):
            if not math.isfinite(s[k]):
                finite = False
        row_obs, row_ref_pose, row_history, traj = obs[i], ref_pose[i], history[i], trajs[i]
        if not finite:
            s[:] = saved
            status[i] = STATUS_NON_FINITE
            reward[i] = 0.0
            observe(s, step, traj, key, config, plant, row_history, row_obs, row_ref_pose, ref)
            continue
        steps[i] = step + 1
        smooth = plant[P_TIME_CONSTANT] > 0.0 or plant[P_NO_LOAD_SPEED] > 0.0
        for j in range(NUM_WHEELS):
            torque[i, j] = s[S_IMPULSE + j] / dt if smooth else applied[j]
            command[i, j] = u[j]
            traction_force[i, j] = s[S_GROUND_IMPULSE + j] / dt
        slip_velocity(s, plant, wheel_slip[i])
        saturated[i] = sat
        measure(s, step + 1, plant, dt, encoder_count[i], row_history)
        err = observe(s, step + 1, traj, key, config, plant, row_history, row_obs, row_ref_pose, ref)
        ephi = wrap_angle(row_ref_pose[2] - s[S_PHI])
        reward[i] = tracking_reward(err, ephi, effort, rate, config)
        status[i] = STATUS_ERROR_BOUND if err > config[CFG_ERROR_BOUND] else STATUS_OK


#: Batches at least this large are stepped by :func:`step_batch_parallel`.
PARALLEL_MIN_ROWS = 2048
_CHUNK = 1024


@njit(parallel=True, nogil=True)
def step_batch_parallel(active: np.ndarray, action: np.ndarray, batch: Batch) -> None:
    """:func:`step_rows` over all rows, in chunks spread over the CPU's threads.

    Rows are independent, so the result is bit for bit that of the serial call.
    """
    n = batch.state.shape[0]
    for c in numba.prange((n + _CHUNK - 1) // _CHUNK):
        step_rows(c * _CHUNK, min(n, (c + 1) * _CHUNK), active, action, batch)
