"""Model predictive control of the wheel speeds, solved by OSQP, under the shared kinematic outer loop.

The outer loop (:mod:`baselines.outer_loop`) gives the wheel-speed reference ``qdot_d`` and its
rate ``qddot_d``; the MPC plans ``N`` commands over the nominal wheel model, tracking the
reference extrapolated as ``qdot_d + qddot_d t`` and the wheel-angle error (its integral, as in
:mod:`baselines.smc`), with the torque limit as a hard constraint ``|U_i| <= torque_limit``: the
condensed QP of :class:`baselines.mpc_problem.WheelSpeedQP`. Why on the wheel speeds and not on the
pose: the wheel dynamics ``M0 qddot + D0 qdot = u`` are linear, so the QP is the same at every
step (one factorisation per robot, only its linear term changes) and the rotation of the pose stays
in the outer loop, as for the other inner loops.

What the prediction includes:

- **delay and latency**: the :class:`~baselines.predictor.SmithPredictor` predicts the state at
  the step the command acts from the commands still in flight (the command buffer, whose states
  are known) and over the believed latency; the plan starts there;
- **lag**: with ``model_time_constant > 0`` the motor torque is a state of the prediction,
  starting from the believed one;
- **offset-free tracking**: a steady-state Kalman filter (:class:`baselines.observer.DisturbanceObserver`
  with :func:`~baselines.observer.kalman_gains`) estimates the wheel speeds and a disturbance
  torque ``d`` (a random walk of ``disturbance_noise`` N m a period, speeds measured with
  ``speed_noise`` rad/s) at the measurements' time; ``d`` and the believed dry friction act over
  the whole horizon, and the effort is measured from the steady torque that holds the reference
  against them.

The QP's Hessian is positive definite and constant, so its unconstrained minimiser ``-H^-1 q`` is
one product for every robot at once; where it is within the torque limit it is the QP's solution
(the KKT conditions hold with zero multipliers). Where it is not, a bound is active and OSQP
solves the robot's QP: each robot has its own problem (set up when it first needs one in an
episode, updated in place, warm-started from the shifted plan). A solve that does not end
``solved`` keeps the previous plan shifted by one period (its last command repeated), clipped to
the limit; :attr:`MPCPolicy.solver_failures` counts them, :attr:`MPCPolicy.solves` counts OSQP's
solves. The first move is applied; ``anti_windup`` holds the angle error and the outer integral
of a row whose first move is at the limit.

Defaults: ``horizon = 10`` (0.1 s); ``angle_weight = 12^4``, ``speed_weight = 2 * 12^2``: the
LQR of a wheel's double integrator with these weights and the unit effort weight has its poles at
``(s + 12)^2``, the ADRC's ``controller_bandwidth``; ``speed_noise = 0.05 rad/s`` (the
``randomized`` sensor noise) and ``disturbance_noise = 1 N m``. The measurements are on the
docs page Controllers > MPC. Needs ``osqp`` (the ``mpc`` extra) and scipy.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.batch import apply_matrix
from baselines.observer import DisturbanceObserver, kalman_gains
from baselines.options import Option
from baselines.outer_loop import OUTER_LOOP_OPTIONS, KinematicOuterLoop
from baselines.policy import ANTI_WINDUP_OPTION, ScriptedPolicy
from baselines.predictor import BELIEF_OPTIONS, MODEL_BELIEF_OPTIONS
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.physics.layout import NUM_WHEELS
from mecanum_gym.specs import real, whole

__all__ = ["OSQP_SETTINGS", "MPCPolicy"]

#: OSQP's settings for every robot's problem: tight tolerances, and a fixed interval of rho updates
#: (OSQP's interval is a fraction of the set-up time when 0, which would make the plans depend on
#: the timing). A solution with an active bound is polished (solved again on its active set, exact
#: to rounding); without one there is nothing to polish (and OSQP would print so at every step).
OSQP_SETTINGS: dict[str, Any] = {
    "verbose": False,
    "eps_abs": 1e-8,
    "eps_rel": 1e-8,
    "polishing": False,
    "max_iter": 4000,
    "adaptive_rho_interval": 25,
    "warm_starting": True,
}


#: A first move this close to the limit (relative) counts as saturated for the anti-windup.
_AT_LIMIT = 1.0 - 1e-6


def _osqp() -> Any:
    try:
        import osqp
    except ImportError as error:
        raise ValueError(
            f"the mpc controller needs osqp (pip install 'mecanum-track[mpc]'): {error}"
        ) from error
    return osqp


class MPCPolicy(ScriptedPolicy):
    """Wheel-speed MPC under the shared kinematic outer loop, one OSQP problem per robot.

    Options (besides the outer loop's ``outer_kp``, ``outer_ki``, ``outer_integral_band``, see
    :mod:`baselines.outer_loop`):

    - ``horizon`` (10): the number of periods planned;
    - ``angle_weight`` (20736), ``speed_weight`` (288): the stage weights ``Q_e`` and ``Q_v``
      against the unit effort weight (:mod:`baselines.mpc_problem`);
    - ``disturbance_noise`` (1.0 N m), ``speed_noise`` (0.05 rad/s): the Kalman filter's noises;
    - ``anti_windup``: hold the angle error and the outer integral of a row at the limit (True);
    - the beliefs ``model_delay``, ``model_latency`` (s, whole control periods),
      ``model_time_constant`` (s) and ``model_coulomb_friction`` (N m), all 0
      (:mod:`baselines.predictor`); ``predictor_filter`` is not used (the filter estimates).

    :param env: a MecanumTrack env (see :func:`baselines.policy.control_context`).
    :param options: the options above.
    :raises ValueError: a bad option, or osqp is not installed.
    """

    name: ClassVar[str] = "mpc"
    estimates: ClassVar[bool] = True
    declared_options: ClassVar[dict[str, Option]] = {
        **OUTER_LOOP_OPTIONS,
        "horizon": Option(10, whole(at_least=1)),
        "angle_weight": Option(12.0**4, real(above=0.0)),
        "speed_weight": Option(2.0 * 12.0**2, real(at_least=0.0)),
        "disturbance_noise": Option(1.0, real(above=0.0)),
        "speed_noise": Option(0.05, real(above=0.0)),
        **ANTI_WINDUP_OPTION,
        **BELIEF_OPTIONS,
        **MODEL_BELIEF_OPTIONS,
    }

    def _build(self) -> None:
        from baselines.mpc_problem import WheelSpeedQP

        self._osqp = _osqp()
        robot = self.context.robot
        self.dt = self.context.control_period
        self.outer = KinematicOuterLoop(robot, self.dt, self.options, self.memory)
        model = self.predictor.model
        self.problem = WheelSpeedQP(
            model, self.options["horizon"], self.options["angle_weight"], self.options["speed_weight"]
        )
        self.observer = DisturbanceObserver(
            "kalman",
            self.predictor,
            *kalman_gains(model, self.options["disturbance_noise"], self.options["speed_noise"]),
            self.memory,
        )
        n = self.options["horizon"]
        self.memory.declare("wheel_angle_error", (NUM_WHEELS,))
        self.memory.declare("mpc_plan", (n, NUM_WHEELS))
        self.memory.declare("mpc_dual", (n, NUM_WHEELS))
        #: How many OSQP solves did not end ``solved`` (each replaced by the shifted previous plan).
        self.solver_failures = 0
        #: How many QPs OSQP solved (those whose unconstrained minimiser left the bounds).
        self.solves = 0
        self._solvers: list[Any] = []

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_solvers"] = []  # OSQP's solvers are not picklable: set up again, warm-started
        state["_osqp"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._osqp = _osqp()

    @property
    def disturbance(self) -> NDArray[np.float64]:
        """``(B, 4)`` the Kalman filter's disturbance torque, N m (a copy)."""
        return self.observer.disturbance.copy()

    @property
    def plan(self) -> NDArray[np.float64]:
        """``(B, N, 4)`` the last plan of every row, N m (a copy); its first move was applied."""
        return self.memory["mpc_plan"].copy()

    def _solver(self) -> Any:
        from scipy import sparse

        size = NUM_WHEELS * self.options["horizon"]
        limit = np.full(size, self.context.torque_limit)
        solver = self._osqp.OSQP()
        solver.setup(
            sparse.triu(self.problem.hessian, format="csc"),
            np.zeros(size),
            sparse.identity(size, format="csc"),
            -limit,
            limit,
            **OSQP_SETTINGS,
        )
        return solver

    def _predicted(self, obs: DecodedObservation) -> DecodedObservation:
        self.observer.update(obs.wheel_speeds)
        speeds, disturbance = self.observer.speeds, self.observer.disturbance
        if not self.predictor.active:
            self.predictor.predict(obs)  # the motor torque of this step
            return replace(obs, wheel_speeds=speeds.copy())
        return self.predictor.predict(obs, speeds=speeds, disturbance=disturbance)

    def _integration_gate(self, torque: NDArray[np.float64]) -> NDArray[np.float64]:
        if not self.options["anti_windup"]:
            return np.ones(torque.shape[0])
        at_limit = np.abs(torque) >= _AT_LIMIT * self.context.torque_limit
        return np.asarray(~at_limit.any(axis=-1), dtype=np.float64)

    def _torque(self, obs: DecodedObservation) -> NDArray[np.float64]:
        qdot_d, qddot_d = self.outer.references(obs)
        speeds = obs.wheel_speeds
        n = self.options["horizon"]
        angle_error = self.memory["wheel_angle_error"]
        motor = self.predictor.motor_torque
        state = np.concatenate(
            (angle_error, speeds, np.zeros_like(speeds) if motor is None else motor), axis=-1
        )
        torques = np.repeat(self.observer.disturbance[:, None, :], n, axis=1)
        coulomb = self.options["model_coulomb_friction"]
        if coulomb > 0.0:
            mid = (np.arange(n) + 0.5)[None, :, None] * self.dt
            torques -= coulomb * np.sign(qdot_d[:, None, :] + mid * qddot_d[:, None, :])
        linear = self.problem.linear_term(
            state, speed_reference=qdot_d, acceleration_reference=qddot_d, torques=torques
        )
        self._solve(linear)
        torque = self.memory["mpc_plan"][:, 0].copy()
        gate = self._integration_gate(torque)
        angle_error += (self.dt * gate)[:, None] * (qdot_d - speeds)
        self.outer.integrate(obs, gate)
        return torque

    def _solve(self, linear: NDArray[np.float64]) -> None:
        """Every row's plan: the unconstrained minimiser, or OSQP's solution where a bound is active.

        A failed OSQP solve keeps the shifted previous plan.
        """
        batch = linear.shape[0]
        plans, duals = self.memory["mpc_plan"], self.memory["mpc_dual"]
        starts = self.predictor.memory["predictor_steps"] == 0.0
        if len(self._solvers) != batch:
            self._solvers = [None] * batch
        limit = self.context.torque_limit
        free = apply_matrix(self.problem.unconstrained, linear)
        inside = np.abs(free).max(axis=-1) <= limit
        plans[inside] = free[inside].reshape(-1, *plans.shape[1:])
        duals[inside] = 0.0
        solved = int(self._osqp.SolverStatus.OSQP_SOLVED)
        for i in range(batch):
            if starts[i]:
                self._solvers[i] = None  # a new episode: a fresh problem when it needs one
            if inside[i]:
                continue
            if self._solvers[i] is None:
                self._solvers[i] = self._solver()
            shifted = np.concatenate((plans[i, 1:], plans[i, -1:]))
            shifted_dual = np.concatenate((duals[i, 1:], duals[i, -1:]))
            solver = self._solvers[i]
            self.solves += 1
            try:
                solver.update(q=linear[i])
                solver.warm_start(x=shifted.ravel(), y=shifted_dual.ravel())
                result = solver.solve(raise_error=False)
                ok = result.info.status_val == solved and np.all(np.isfinite(result.x))
                # OSQP's own test of an active bound: its distance below the multiplier's size.
                if ok and np.any((result.y > limit - result.x) | (-result.y > result.x + limit)):
                    solver.update_settings(polishing=True)
                    result = solver.solve(raise_error=False)
                    solver.update_settings(polishing=False)
                    ok = result.info.status_val == solved and np.all(np.isfinite(result.x))
            except (ValueError, RuntimeError):
                ok = False
            if ok:
                plans[i] = np.clip(result.x.reshape(plans[i].shape), -limit, limit)
                duals[i] = result.y.reshape(duals[i].shape)
            else:
                self.solver_failures += 1
                plans[i] = np.clip(shifted, -limit, limit)
                duals[i] = shifted_dual
