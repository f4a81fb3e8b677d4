"""The neural-network adaptive sliding-mode controller (NNASMC), eqs. (18)-(23) of the paper.

With the uncertainty ``g = M0^-1 E`` of eq. (11) the plant is ``qddot = M0^-1 u - H0 qdot - g``
(12) and the sliding-mode law (17) becomes eq. (18),

    u = M0 (lambda1 s + lambda2 sgn(s) + f(z)),   f = Lambda (qdot_d - qdot) + qddot_d + H0 qdot + g,

with ``s`` and the gains of :mod:`baselines.smc`. A Gaussian RBF network (:mod:`baselines.rbf`)
estimates the unknown part on line, ``f_hat = W_hat^T h(z)`` (19)-(21), with the weight law
``dW_hat/dt = Gamma h(z) s^T`` (22); with ``s`` defined as reference minus measured this sign makes
``V = s^T s / 2 + tr(W~^T Gamma^-1 W~) / 2`` non-increasing up to the approximation error.

``learn`` says what the network learns:

- ``"uncertainty"`` (default): the known nominal terms of (17) are kept and the network learns
  only ``g``, ``u = M0 (lambda1 s + lambda2 sgn(s) + Lambda (qdot_d - qdot) + qddot_d + H0 qdot +
  g_hat)``. With ``W_hat = 0`` it is exactly the SMC, so the network can only add what the model
  misses.
- ``"full"``: the network learns all of ``f``, as eq. (18) is written. It starts from
  ``u = M0 (lambda1 s + lambda2 sgn(s))`` and has to learn the reference feed-forward and the
  nominal friction too, which it does as an integral of ``s``, so it is no longer exact on the
  exact model (``nominal``).

The network input (23) is ``z = (e, edot, qdot, qddot)``: the wheel-angle error ``e = q_d - q``,
the wheel-speed error ``edot = qdot_d - qdot``, the wheel speeds, and the wheel accelerations,
which are not measured: they are estimated by a filtered difference of the measured wheel speeds
(:mod:`baselines.filters`, time constant ``acceleration_filter``), or left out with
``acceleration_input=False`` (then ``z`` has 12 entries). Each group of four is divided by its
entry of ``input_scale`` before the basis.

Not given by the paper, and chosen here (the sweep and the reasons are on
the docs' page "Controllers: NNASMC"):

- ``nodes = 9`` Gaussians with centres on the diagonal of the scaled input space,
  ``c_j = c_j (1, ..., 1)`` with ``c_j`` evenly spaced on ``[-center_range, center_range]``
  (``center_range = 1``), and a common width ``b = width = 3`` in scaled units;
- ``input_scale = (1 rad, 5 rad/s, 20 rad/s, 50 rad/s^2)`` for ``(e, edot, qdot, qddot)``;
- ``gamma = 50``. Where the basis varies little, ``dW_hat/dt = Gamma h s^T`` makes
  ``f_hat = W_hat^T h`` an integral of ``s`` with gain ``k = Gamma ||h||^2``: the law adds an
  integral action to the reaching law, ``sdot = -lambda1 s - k int(s) dt + ...``;
- ``sigma = 0.01``: sigma-modification (a leak of the weights at ``gamma sigma``, the guard
  against weight drift); no norm bound (``weight_bound=None``). See :mod:`baselines.rbf` for the
  bound that sigma guarantees;
- ``acceleration_input = True`` (the paper's input (23)) with ``acceleration_filter = 0.02 s``.

With ``anti_windup`` (default on) the adaptation is held, like the integrators, on a row whose
torque saturates: a saturated torque is not what the law asked for, and learning from its
consequences would teach the network the actuator's limit instead of the plant.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from baselines.filters import FilteredDifference
from baselines.options import Option, gain
from baselines.rbf import RBFNetwork
from baselines.smc import SMCPolicy
from mecanum_gym.envs.observation import DecodedObservation
from mecanum_gym.physics.layout import NUM_WHEELS
from mecanum_gym.specs import flag, one_of, optional, real, whole

__all__ = ["MAX_NODES", "NNASMCPolicy"]

#: The most nodes of the Gaussian basis (each costs a weight per wheel and input in every row).
MAX_NODES = 1000


class NNASMCPolicy(SMCPolicy):
    """The paper's NNASMC (18)-(23) under the shared kinematic outer loop.

    Options: those of :class:`~baselines.smc.SMCPolicy` and

    - ``learn``: ``"uncertainty"`` (default) or ``"full"``;
    - ``nodes`` (9, at most :data:`MAX_NODES`), ``center_range`` (1.0), ``width`` (3.0): the Gaussian
      basis;
    - ``input_scale``: four numbers for ``(e, edot, qdot, qddot)`` (1, 5, 20, 50);
    - ``acceleration_input`` (True) and ``acceleration_filter`` (0.02 s): the estimated wheel
      accelerations in the input;
    - ``gamma`` (50): the adaptation gain; ``sigma`` (0.01, 0 turns the leak off): the
      sigma-modification; ``weight_bound`` (None): the norm bound on ``W_hat``.

    :param env: a MecanumTrack env (see :func:`baselines.policy.control_context`).
    :param options: the options above.
    """

    name: ClassVar[str] = "nnasmc"
    declared_options: ClassVar[dict[str, Option]] = {
        **SMCPolicy.declared_options,
        "learn": Option("uncertainty", one_of("uncertainty", "full")),
        "nodes": Option(9, whole(at_least=1, at_most=MAX_NODES)),
        "center_range": Option(1.0, real(at_least=0.0)),
        "width": Option(3.0, real(above=0.0)),
        "input_scale": Option((1.0, 5.0, 20.0, 50.0), gain(4)),  # e, edot, qdot, qddot
        "acceleration_input": Option(True, flag()),
        "acceleration_filter": Option(0.02, real(above=0.0)),
        "gamma": Option(50.0, real(above=0.0)),
        "sigma": Option(0.01, real(at_least=0.0)),
        "weight_bound": Option(None, optional(real(above=0.0))),
    }

    def _build(self) -> None:
        super()._build()
        options = self.options
        groups = 4 if options["acceleration_input"] else 3
        scale = np.repeat(np.asarray(options["input_scale"][:groups]), NUM_WHEELS)
        nodes = options["nodes"]
        reach = options["center_range"] if nodes > 1 else 0.0
        positions = np.linspace(-reach, reach, nodes)
        self.network = RBFNetwork(
            centers=np.repeat(positions[:, None], scale.size, axis=1),
            widths=np.full(nodes, options["width"]),
            input_scale=scale,
            outputs=NUM_WHEELS,
            control_period=self.dt,
            gamma=options["gamma"],
            sigma=options["sigma"],
            weight_bound=options["weight_bound"],
            memory=self.memory,
        )
        self.acceleration = (
            FilteredDifference(
                "wheel_acceleration", NUM_WHEELS, self.dt, options["acceleration_filter"], self.memory
            )
            if options["acceleration_input"]
            else None
        )
        self._basis: NDArray[np.float64] | None = None

    @property
    def weights(self) -> NDArray[np.float64]:
        """``W_hat`` of every row, shape ``(B, nodes, 4)`` (a copy)."""
        return self.network.weights

    def _compensation(
        self,
        obs: DecodedObservation,
        angle_error: NDArray[np.float64],
        speed_error: NDArray[np.float64],
        qddot_d: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        parts = [angle_error, speed_error, obs.wheel_speeds]
        if self.acceleration is not None:
            parts.append(self.acceleration.update(obs.wheel_speeds))
        self._basis = self.network.features(np.concatenate(parts, axis=-1))
        estimate = self.network.output(self._basis)
        if self.options["learn"] == "full":
            return estimate
        return super()._compensation(obs, angle_error, speed_error, qddot_d) + estimate

    def _learn(self, sliding: NDArray[np.float64], gate: NDArray[np.float64]) -> None:
        if self._basis is None:
            raise RuntimeError("the basis is computed by _compensation, which runs before _learn")
        self.network.adapt(self._basis, sliding, gate)
