"""Where every number lives in the kernel's arrays: state, plant row, config vector, observation.

Pure constants, imported by the compiled modules (numba folds them in) and by the Python side that
fills the arrays; nothing else spells an index. The trajectory and disturbance rows are described
in :mod:`mecanum_gym.scenario.trajectories` and :mod:`mecanum_gym.scenario.disturbances`.

The robot has ``NUM_WHEELS`` wheels; an action is their ``ACTION_SIZE`` normalised torques.

State of one robot, ``STATE_SIZE`` float64 entries:

=================  =====  =====================================================================
name               size   what
=================  =====  =====================================================================
``S_WHEEL_SPEED``  4      wheel speeds ``qdot`` (rad/s)
``S_POSE``         3      world pose ``(x, y, phi)`` (m, m, rad); ``S_X``, ``S_Y``, ``S_PHI``
``S_MOTOR_TORQUE`` 4      the lagged motor torques ``u`` (N m; used with a ``time_constant``)
``S_WHEEL_ANGLE``  4      wheel angles ``q`` since the reset (rad; read by the encoders)
``S_IMPULSE``      4      ``integral u_wheel dt`` since the start of the control period (N m s)
``S_BODY_VELOCITY`` 3     body-frame velocity ``v = (vx, vy, w)`` (m/s, m/s, rad/s); ``F qdot``
                          under the paper's dynamics
``S_GROUND_IMPULSE`` 4    ``integral f dt`` since the start of the control period of the ground's
                          force along each roller axis (N s)
=================  =====  =====================================================================

The entries from ``S_EFFECTS`` on belong to the real-robot effects; the integrator advances them
only for a robot that has an effect with state (:func:`mecanum_gym.physics.integrator.integrated_size`).

The inputs of a derivative function, ``INPUT_SIZE`` entries: ``U_TORQUE`` (4, the torques the
motors are commanded, N m), ``U_DISTURBANCE`` (4, the disturbance torques, N m) and
``U_DRY_FRICTION`` (4, the dry friction torques on the wheels, held over a step, N m).

Plant row of one robot, ``PLANT_COLS`` float64 entries, the true plant as data (see
:mod:`mecanum_gym.scenario.plant`):

=================  =====  =====================================================================
name               size   what
=================  =====  =====================================================================
``P_DYNAMICS``     1      the dynamics model, ``DYNAMICS_*``
``P_MINV``         16     ``M^-1``, row-major (kg^-1 m^-2)
``P_FKIN``         12     forward kinematics ``F`` (3 x 4), row-major (m)
``P_FRICTION``     1      viscous wheel friction ``D`` (N m s/rad)
``P_INERTIA``      16     the inertia the wheels' dry friction acts on, row-major (kg m^2): ``M``,
                          or ``I_w I`` for the free wheels of ``traction``
``P_TORQUE_LIMIT`` 1      the motor's stall torque (N m)
``P_TIME_CONSTANT`` 1     lag of the motor torque (s; 0: none)
``P_NO_LOAD_SPEED`` 1     end of the torque-speed line (rad/s; 0: no line)
``P_COULOMB``      1      dry wheel friction (N m)
``P_DELAY_STEPS``  1      actuation delay (control periods)
``P_LATENCY_STEPS`` 1     measurement latency (control periods)
``P_ENCODER_COUNTS`` 1    counts per wheel revolution (0: exact wheel speeds)
``P_MASS``         1      true mass ``m`` (kg)
``P_YAW_INERTIA``  1      true yaw inertia ``I_z`` (kg m^2)
``P_WHEEL_INERTIA`` 1     wheel inertia ``I_w`` (kg m^2)
``P_RADIUS``       1      wheel radius ``R`` (m)
``P_LEVER``        1      ``k = L + W`` (m)
``P_MU``           1      friction coefficient of the rollers on the floor
``P_SLIP_SCALE``   1      slip velocity scale ``s_0`` of the friction curve (m/s)
``P_LOADS``        4      normal loads of the wheels (N)
``P_RIGID_INV``    9      ``(M_b + I_w J^T J)^-1``, row-major
``P_CONTACT_GAIN`` 16     ``K0 = (R^2 / 2) (J M_b^-1 J^T + I / I_w)``, row-major (1/kg)
``P_CONTACT_GAIN_INV`` 16 ``K0^-1``, row-major (kg)
=================  =====  =====================================================================

A measurement (what the sensors read at one control step, before their noise) has
``MEASUREMENT_SIZE`` entries: ``M_POSE`` (3, x, y, phi) and ``M_WHEEL_SPEED`` (4).

The observation of one robot, ``OBS_SIZE`` float32 entries (the table, with units and bounds, is
:mod:`mecanum_gym.envs.observation`'s): ``OBS_POSE_ERROR`` (3, ``OBS_ERR_X``, ``OBS_ERR_Y``,
``OBS_ERR_PHI``: reference minus measured), ``OBS_COS_PHI`` and ``OBS_SIN_PHI`` (the measured
heading), ``OBS_REF_VELOCITY`` (3) and ``OBS_REF_ACCELERATION`` (3) of the reference, and
``OBS_WHEEL_SPEED`` (4, the measured wheel speeds times ``WHEEL_SPEED_SCALE``). Every entry is
clipped to ``+-FLOAT32_MAX``, the largest float32.
"""

from __future__ import annotations

#: The robot's wheels, numbered 1 to 4 as in eq. (5) of the paper.
NUM_WHEELS = 4
#: The env's action: the normalised torques of the wheels.
ACTION_SIZE = NUM_WHEELS

# State of one robot.
S_WHEEL_SPEED = 0
S_POSE = 4
S_X = 4
S_Y = 5
S_PHI = 6
S_EFFECTS = 7
S_MOTOR_TORQUE = 7
S_WHEEL_ANGLE = 11
S_IMPULSE = 15
S_BODY_VELOCITY = 19
S_GROUND_IMPULSE = 22
STATE_SIZE = 26

# Inputs of a derivative function.
U_TORQUE = 0
U_DISTURBANCE = 4
U_DRY_FRICTION = 8
INPUT_SIZE = 12

# Plant row of one robot.
P_DYNAMICS = 0
P_MINV = 1
P_FKIN = 17
P_FRICTION = 29
P_INERTIA = 30
P_TORQUE_LIMIT = 46
P_TIME_CONSTANT = 47
P_NO_LOAD_SPEED = 48
P_COULOMB = 49
P_DELAY_STEPS = 50
P_LATENCY_STEPS = 51
P_ENCODER_COUNTS = 52
P_MASS = 53
P_YAW_INERTIA = 54
P_WHEEL_INERTIA = 55
P_RADIUS = 56
P_LEVER = 57
P_MU = 58
P_SLIP_SCALE = 59
P_LOADS = 60
P_RIGID_INV = 64
P_CONTACT_GAIN = 73
P_CONTACT_GAIN_INV = 89
PLANT_COLS = 105

#: Dynamics models (``P_DYNAMICS``): the paper's Lagrangian wheel dynamics, eqs. (5)-(11).
DYNAMICS_PAPER = 0
#: The rigid body on rollers that never slip (:mod:`mecanum_gym.physics.robot`).
DYNAMICS_NEWTON_EULER = 1
#: The body and four wheels on traction-limited rollers (:mod:`mecanum_gym.physics.traction`).
DYNAMICS_TRACTION = 2

# A measurement.
M_POSE = 0
M_WHEEL_SPEED = 3
MEASUREMENT_SIZE = 7

# Trajectory rows: [kind, heading0, heading_rate, p0, p1, ...].
TRAJ_COLS = 24
TRAJ_KINDS = TRAJ_CIRCLE, TRAJ_FIGURE_EIGHT, TRAJ_SQUARE, TRAJ_LINE, TRAJ_RANDOM = (0, 1, 2, 3, 4)
RANDOM_HARMONICS = 3

# Disturbance rows: [kind, amplitude, frequency, phase, t_start, t_end, mask1..mask4].
DIST_COLS = 10
DIST_KINDS = DIST_NONE, DIST_SINE, DIST_RECT, DIST_SQUARE_WAVE, DIST_WHITE_NOISE = (0, 1, 2, 3, 4)

# The float64 config vector shared by all rows.
CFG_DT = 0
CFG_SUBSTEPS = 1
CFG_TORQUE_LIMIT = 2
CFG_ERROR_BOUND = 3
CFG_POSITION_SCALE = 4
CFG_HEADING_SCALE = 5
CFG_EFFORT_WEIGHT = 6
CFG_RATE_WEIGHT = 7
CFG_NOISE_POSITION = 8
CFG_NOISE_HEADING = 9
CFG_NOISE_WHEEL = 10
CFG_SLIP_SUBSTEPS = 11
CFG_SIZE = 12

# The observation of one robot: the pose error's three entries, the measured heading's cosine and
# sine, then the reference velocity (3) and acceleration (3) and the wheel speeds (4).
OBS_POSE_ERROR = OBS_ERR_X = 0
OBS_ERR_Y, OBS_ERR_PHI, OBS_COS_PHI, OBS_SIN_PHI = 1, 2, 3, 4
OBS_REF_VELOCITY, OBS_REF_ACCELERATION, OBS_WHEEL_SPEED, OBS_SIZE = 5, 8, 11, 15
#: What the measured wheel speeds are multiplied by in the observation: 20 rad/s (1.8 m/s of
#: rolling) becomes 1.0, so that every entry is of order one for a learning agent.
WHEEL_SPEED_SCALE = 0.05
#: The largest float32: the bound of the observation's unbounded entries.
FLOAT32_MAX = 3.4028234663852886e38

# Status codes written by the step.
STATUS_OK = 0
STATUS_ERROR_BOUND = 1
STATUS_NON_FINITE = 2
