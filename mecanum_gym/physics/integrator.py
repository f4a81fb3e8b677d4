"""The compiled integrators: classical fourth-order Runge-Kutta, and implicit-explicit midpoint for slip.

The torque command is held over the period (zero-order hold). The time-varying disturbance is
evaluated at the stage times, so a smooth disturbance keeps the fourth order; white noise is
held over the control period. A physics step that contains a jump of the disturbance (a window
edge, a square wave's switch) is split at the jump. The robot enters only through
:func:`mecanum_gym.physics.dynamics.derivative`, the state size and the dry friction (see
:func:`step_piece`). The slip model's stiff contact is integrated by :func:`traction_piece` instead
(the method is described in :mod:`mecanum_gym.physics.traction`).
"""

from __future__ import annotations

import numpy as np

from mecanum_gym.physics.actuator import actuator_derivative, coulomb_step
from mecanum_gym.physics.disturbances import next_edge, smooth_disturbance
from mecanum_gym.physics.dynamics import derivative
from mecanum_gym.physics.jit import inlined, jitted
from mecanum_gym.physics.layout import (
    DYNAMICS_PAPER,
    DYNAMICS_TRACTION,
    INPUT_SIZE,
    NUM_WHEELS,
    P_COULOMB,
    P_DYNAMICS,
    P_ENCODER_COUNTS,
    P_NO_LOAD_SPEED,
    P_TIME_CONSTANT,
    S_EFFECTS,
    S_GROUND_IMPULSE,
    S_IMPULSE,
    S_WHEEL_SPEED,
    STATE_SIZE,
    U_DISTURBANCE,
    U_DRY_FRICTION,
    U_TORQUE,
)
from mecanum_gym.physics.robot import paper_body_velocity
from mecanum_gym.physics.traction import (
    STEP_SCRATCH,
    contact_at,
    traction_midpoint_end,
    traction_midpoint_stage,
    traction_rates,
)

#: Rows of the scratch array the integrator uses; its columns must hold a state, an input and the
#: scratch of a slip-model step.
WORK_ROWS = 11
WORK_COLS = max(STATE_SIZE, INPUT_SIZE, STEP_SCRATCH)


@inlined
def integrated_size(plant: np.ndarray) -> int:
    """How much of the state the integrator advances for this plant row.

    The entries from ``S_EFFECTS`` on (motor torques, wheel angles, torque impulse, body velocity,
    ground impulse) only for a row with a lag, a torque-speed line or encoders, or a body model
    other than the paper's; the paper robot's ``S_EFFECTS`` entries otherwise (its body velocity
    is ``F qdot``, set after the step, and it has no ground forces).
    """
    if plant[P_DYNAMICS] != DYNAMICS_PAPER:
        return STATE_SIZE
    if plant[P_TIME_CONSTANT] > 0.0 or plant[P_NO_LOAD_SPEED] > 0.0 or plant[P_ENCODER_COUNTS] > 0.0:
        return STATE_SIZE
    return S_EFFECTS


@inlined
def _set_inputs(u: np.ndarray, disturbance: np.ndarray, dry: np.ndarray, inputs: np.ndarray) -> None:
    """``inputs = (u, disturbance, dry)`` in the ``U_*`` layout."""
    for j in range(NUM_WHEELS):
        inputs[U_TORQUE + j] = u[j]
        inputs[U_DISTURBANCE + j] = disturbance[j]
        inputs[U_DRY_FRICTION + j] = dry[j]


@inlined
def disturbance_stages(
    dist: np.ndarray,
    ta: float,
    tb: float,
    noise: np.ndarray,
    weight: float,
    mean_dist: np.ndarray,
    mean_windowed: np.ndarray,
    stages: np.ndarray,
) -> None:
    """The disturbance at the stage times ``ta``, ``(ta + tb) / 2``, ``tb`` of a piece into ``stages[0:3]``.

    Adds ``weight`` times the Simpson mean of the disturbance over the piece to ``mean_dist``, and
    that of its deterministic (windowed) terms alone to ``mean_windowed``.
    """
    d0, dm, d1 = stages[0], stages[1], stages[2]
    mid = ta + 0.5 * (tb - ta)
    smooth_disturbance(dist, ta, mid, d0)
    smooth_disturbance(dist, mid, mid, dm)
    smooth_disturbance(dist, tb, mid, d1)
    for j in range(NUM_WHEELS):
        mean_windowed[j] += weight * (d0[j] + 4.0 * dm[j] + d1[j]) / 6.0
        d0[j] += noise[j]
        dm[j] += noise[j]
        d1[j] += noise[j]
        mean_dist[j] += weight * (d0[j] + 4.0 * dm[j] + d1[j]) / 6.0


@inlined
def _rk4(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    stages: np.ndarray,
    dry: np.ndarray,
    work: np.ndarray,
    n: int,
) -> None:
    """:func:`rk4_piece` on the first ``n`` entries of the state (inlined, so ``n`` is a constant)."""
    h = tb - ta
    k1, k2, k3, k4, tmp = work[0], work[1], work[2], work[3], work[4]
    inputs = work[5, :INPUT_SIZE]
    mid = ta + 0.5 * h
    _set_inputs(u, stages[0], dry, inputs)
    derivative(ta, x, inputs, plant, k1)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k1[i]
    _set_inputs(u, stages[1], dry, inputs)
    derivative(mid, tmp, inputs, plant, k2)
    for i in range(n):
        tmp[i] = x[i] + 0.5 * h * k2[i]
    derivative(mid, tmp, inputs, plant, k3)
    for i in range(n):
        tmp[i] = x[i] + h * k3[i]
    _set_inputs(u, stages[2], dry, inputs)
    derivative(tb, tmp, inputs, plant, k4)
    for i in range(n):
        x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@inlined
def rk4_piece(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    stages: np.ndarray,
    dry: np.ndarray,
    work: np.ndarray,
) -> None:
    """One classical RK4 step of ``x`` from ``ta`` to ``tb``, a piece free of disturbance jumps.

    ``stages`` holds the disturbance at ``ta``, the midpoint and ``tb``; ``dry`` the dry friction
    torques, held over the piece. Advances :func:`integrated_size` entries of the state.
    """
    if integrated_size(plant) == S_EFFECTS:
        _rk4(x, u, ta, tb, plant, stages, dry, work, S_EFFECTS)
    else:
        _rk4(x, u, ta, tb, plant, stages, dry, work, STATE_SIZE)


@inlined
def step_piece(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    stages: np.ndarray,
    work: np.ndarray,
) -> None:
    """Advance ``x`` over one piece, with the dry friction if the plant has any.

    While every wheel turns the same way over the piece, the dry friction ``-F_c sign(qdot)`` is a
    held torque of the RK4 step (fourth order). If a wheel is at rest at the start or its speed
    changes sign, the piece is done again without it, followed by the implicit stick-slip step
    :func:`~mecanum_gym.physics.actuator.coulomb_step` (first order, at the stops only).
    """
    dry, saved = work[6, :4], work[7, :STATE_SIZE]
    fc = plant[P_COULOMB]
    held = fc > 0.0  # the first attempt holds the dry friction of each wheel's direction
    for j in range(NUM_WHEELS):
        held = held and x[S_WHEEL_SPEED + j] != 0.0
    for j in range(NUM_WHEELS):
        dry[j] = (-fc if x[S_WHEEL_SPEED + j] > 0.0 else fc) if held else 0.0
    if held:
        for i in range(STATE_SIZE):
            saved[i] = x[i]
    # one call site of the (inlined) Runge-Kutta step, for the size of the compiled code
    for attempt in range(2):
        rk4_piece(x, u, ta, tb, plant, stages, dry, work)
        if fc <= 0.0:
            return
        if attempt == 0 and held:
            turning = True
            for j in range(NUM_WHEELS):
                speed = x[S_WHEEL_SPEED + j]
                turning = turning and (speed > 0.0) == (dry[j] < 0.0) and speed != 0.0
            if turning:
                return
            for i in range(STATE_SIZE):
                x[i] = saved[i]
            for j in range(NUM_WHEELS):
                dry[j] = 0.0
        else:
            coulomb_step(x, plant, tb - ta, work[5])  # the row of the RK4 stages' inputs
            return


@jitted
def traction_piece(
    x: np.ndarray,
    u: np.ndarray,
    ta: float,
    tb: float,
    plant: np.ndarray,
    dist: np.ndarray,
    noise: np.ndarray,
    substeps: int,
    work: np.ndarray,
) -> None:
    """The slip model from ``ta`` to ``tb`` (a piece free of disturbance jumps) in ``substeps`` steps.

    Each is the implicit-explicit midpoint rule of :mod:`~mecanum_gym.physics.traction` (the contact
    forces implicit at the midpoint, the rest by the explicit midpoint rule, with the disturbance at
    the step's start and mid time): :func:`~mecanum_gym.physics.traction.traction_midpoint_stage`,
    then :func:`~mecanum_gym.physics.traction.traction_midpoint_end`. The dry friction's implicit stop
    step :func:`~mecanum_gym.physics.actuator.coulomb_step` follows each step, on each wheel alone (the
    wheels are their own degrees of freedom; Lie splitting, first order at the stops only).
    """
    rates, inputs, d, zero = work[0], work[1, :INPUT_SIZE], work[2, :4], work[2, 4:8]
    scratch, stage = work[3], work[4]
    for j in range(NUM_WHEELS):
        zero[j] = 0.0
    mid = ta + 0.5 * (tb - ta)
    h = (tb - ta) / substeps
    stops = plant[P_COULOMB] > 0.0
    for k in range(substeps):
        for half in range(2):  # the rates at the step's start, then at its midpoint
            t = ta + (tb - ta) * ((k + 0.5 * half) / substeps)
            smooth_disturbance(dist, t, mid, d)
            for j in range(NUM_WHEELS):
                d[j] += noise[j]
            _set_inputs(u, d, zero, inputs)
            at = x if half == 0 else stage
            actuator_derivative(at, inputs, plant, rates)
            traction_rates(t, at, inputs, plant, rates)
            if half == 0:
                if k == 0 or stops:  # else the scratch holds the contact of the midpoint before
                    contact_at(x, plant, scratch)
                traction_midpoint_stage(x, rates, h, plant, scratch, stage)
            else:
                traction_midpoint_end(x, rates, h, plant, scratch, stage)
        if stops:
            coulomb_step(x, plant, h, work[5])  # a row this function leaves free


@jitted
def integrate_control_period(
    x: np.ndarray,
    u: np.ndarray,
    step: np.int64,
    dt: float,
    substeps: int,
    plant: np.ndarray,
    dist: np.ndarray,
    noise: np.ndarray,
    mean_dist: np.ndarray,
    mean_windowed: np.ndarray,
    slip_substeps: int,
    work: np.ndarray,
) -> None:
    """Advance one robot's state ``x`` in place over control step ``step``.

    ``u`` (the torques commanded to the motors) is held; the applied disturbance is
    ``smooth_disturbance(t) + noise``. The mean disturbance over the period is written to
    ``mean_dist``, that of its deterministic terms to ``mean_windowed``; ``x[S_IMPULSE:]`` starts
    at 0, so it ends as the integral of the motor torques over the period, and so does
    ``x[S_GROUND_IMPULSE:]`` for the ground's forces. The slip model takes ``slip_substeps``
    steps of :func:`traction_piece` in each of the ``substeps`` physics steps. Step boundaries
    are computed from the step index, so the end of one physics step is bit for bit the start of the
    next. ``work`` is scratch space, ``(WORK_ROWS, WORK_COLS)``.
    """
    stages = work[8:11, :4]
    for j in range(NUM_WHEELS):
        mean_dist[j] = 0.0
        mean_windowed[j] = 0.0
        x[S_IMPULSE + j] = 0.0
        x[S_GROUND_IMPULSE + j] = 0.0
    slipping = int(plant[P_DYNAMICS]) == DYNAMICS_TRACTION
    for n in range(substeps):
        ta: float = (step + n / substeps) * dt
        tb = (step + (n + 1.0) / substeps) * dt
        while ta < tb:
            te = next_edge(dist, ta, tb)
            disturbance_stages(dist, ta, te, noise, (te - ta) / dt, mean_dist, mean_windowed, stages)
            if slipping:
                traction_piece(x, u, ta, te, plant, dist, noise, slip_substeps, work)
            else:
                step_piece(x, u, ta, te, plant, stages, work)
            ta = te
    if int(plant[P_DYNAMICS]) == DYNAMICS_PAPER:
        paper_body_velocity(x, plant)
