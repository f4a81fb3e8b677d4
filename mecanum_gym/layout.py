"""Where every number lives in the kernel's arrays: the state, the plant row, the config vector.

Pure constants, imported by the compiled modules (numba folds them in) and by the Python side that
fills the arrays; nothing else spells an index. The trajectory and disturbance rows are described
in :mod:`mecanum_gym.trajectories` and :mod:`mecanum_gym.disturbances`.

State of one robot, ``STATE_SIZE`` float64 entries:

=================  =====  =====================================================================
name               size   what
=================  =====  =====================================================================
``S_WHEEL_SPEED``  4      wheel speeds ``qdot`` (rad/s)
``S_POSE``         3      world pose ``(x, y, phi)`` (m, m, rad); ``S_X``, ``S_Y``, ``S_PHI``
=================  =====  =====================================================================

The inputs of a derivative function, ``INPUT_SIZE`` entries: ``U_TORQUE`` (4, the torques the
actuators are commanded, N m) and ``U_DISTURBANCE`` (4, the disturbance torques, N m).

Plant row of one robot, ``PLANT_COLS`` float64 entries, the true plant as data (see
:mod:`mecanum_gym.plant`):

=================  =====  =====================================================================
name               size   what
=================  =====  =====================================================================
``P_DYNAMICS``     1      the dynamics model, ``DYNAMICS_*``
``P_MINV``         16     ``M^-1``, row-major (kg^-1 m^-2)
``P_FKIN``         12     forward kinematics ``F`` (3 x 4), row-major (m)
``P_FRICTION``     1      viscous wheel friction ``D`` (N m s/rad)
=================  =====  =====================================================================
"""

from __future__ import annotations

# State of one robot.
S_WHEEL_SPEED = 0
S_POSE = 4
S_X = 4
S_Y = 5
S_PHI = 6
STATE_SIZE = 7

# Inputs of a derivative function.
U_TORQUE = 0
U_DISTURBANCE = 4
INPUT_SIZE = 8

# Plant row of one robot.
P_DYNAMICS = 0
P_MINV = 1
P_FKIN = 17
P_FRICTION = 29
PLANT_COLS = 30

#: Dynamics models (``P_DYNAMICS``): the paper's Lagrangian wheel dynamics, eqs. (5)-(11).
DYNAMICS_PAPER = 0

# Trajectory rows: [kind, heading0, heading_rate, p0, p1, ...].
TRAJ_COLS = 24
TRAJ_CIRCLE = 0
TRAJ_FIGURE_EIGHT = 1
TRAJ_SQUARE = 2
TRAJ_LINE = 3
TRAJ_RANDOM = 4
TRAJ_KINDS = (TRAJ_CIRCLE, TRAJ_FIGURE_EIGHT, TRAJ_SQUARE, TRAJ_LINE, TRAJ_RANDOM)
RANDOM_HARMONICS = 3

# Disturbance rows: [kind, amplitude, frequency, phase, t_start, t_end, mask1..mask4].
DIST_COLS = 10
DIST_NONE = 0
DIST_SINE = 1
DIST_RECT = 2
DIST_SQUARE_WAVE = 3
DIST_WHITE_NOISE = 4
DIST_KINDS = (DIST_NONE, DIST_SINE, DIST_RECT, DIST_SQUARE_WAVE, DIST_WHITE_NOISE)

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
CFG_SIZE = 11

# Status codes written by the step.
STATUS_OK = 0
STATUS_ERROR_BOUND = 1
STATUS_NON_FINITE = 2
