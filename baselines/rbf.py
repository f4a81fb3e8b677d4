"""A Gaussian radial-basis-function network with per-robot weights and its adaptive law, eqs. (19)-(22).

The network maps an input ``z`` (``n`` entries) to ``f_hat = W_hat^T h(z)`` (eq. (21)) with the
Gaussian basis of eq. (20),

    h_j(z) = exp(-||z / scale - c_j||^2 / (2 b_j^2)),   j = 1..m,

where ``scale`` brings every input to order one. ``W_hat`` (``m x p``) is adapted on line by the
gradient law (22), ``dW_hat/dt = Gamma h(z) s^T``, with ``s`` the sliding variable. The pure
gradient law lets the weights drift under noise and approximation error; two standard guards of
adaptive control are offered:

- sigma-modification, ``dW_hat/dt = Gamma (h s^T - sigma W_hat)``: a leak towards zero. With
  ``W_hat = 0`` at the start and ``0 < dt Gamma sigma <= 1`` the Euler step is a convex
  combination of ``W_hat`` and ``h s^T / sigma``, so ``||W_hat||_F`` never exceeds
  ``max ||h|| ||s|| / sigma`` over the past steps (and ``||h|| <= sqrt(m)``);
- a norm bound: after each step ``W_hat`` is scaled back onto the ball ``||W_hat||_F <= bound``
  (the projection onto it).

The law is integrated with explicit Euler at the control period.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from baselines.batch import BatchMemory, sum_last

__all__ = ["RBFNetwork"]


class RBFNetwork:
    """Gaussian RBF network, one weight matrix per row of the batch.

    :param centers: ``c``, shape ``(m, n)``, in scaled input units.
    :param widths: ``b``, shape ``(m,)``, in scaled input units (> 0).
    :param input_scale: shape ``(n,)``; the network sees ``z / input_scale`` (> 0).
    :param outputs: ``p``, the number of outputs.
    :param control_period: the Euler step of the weight law, s.
    :param gamma: the adaptation gain ``Gamma`` (> 0).
    :param sigma: the sigma-modification leak (0: none).
    :param weight_bound: the norm bound on ``W_hat`` (None: none).
    :param memory: the policy's memory, where the network declares its weights.
    :raises ValueError: inconsistent shapes, or ``dt Gamma sigma > 1``.
    """

    def __init__(
        self,
        centers: NDArray[np.float64],
        widths: NDArray[np.float64],
        input_scale: NDArray[np.float64],
        outputs: int,
        control_period: float,
        gamma: float,
        sigma: float,
        weight_bound: float | None,
        memory: BatchMemory,
    ) -> None:
        centers = np.asarray(centers, dtype=np.float64)
        widths = np.asarray(widths, dtype=np.float64)
        input_scale = np.asarray(input_scale, dtype=np.float64)
        if centers.ndim != 2 or widths.shape != centers.shape[:1] or input_scale.shape != centers.shape[1:]:
            raise ValueError(
                f"RBF shapes do not match: centers {centers.shape}, widths {widths.shape}, "
                f"input_scale {input_scale.shape}"
            )
        if control_period * gamma * sigma > 1.0:
            raise ValueError(
                f"sigma-modification step dt * gamma * sigma = {control_period * gamma * sigma:.3g} > 1: "
                "the leak would overshoot zero; lower gamma or sigma"
            )
        self.centers = centers
        self.nodes = centers.shape[0]
        self.outputs = outputs
        self.inverse_scale = 1.0 / input_scale
        self.inverse_two_b2 = 1.0 / (2.0 * widths**2)
        self.step = control_period * gamma
        self.sigma = sigma
        self.weight_bound = weight_bound
        self.memory = memory
        memory.declare("rbf_weights", (outputs, self.nodes))

    @property
    def weights(self) -> NDArray[np.float64]:
        """``W_hat`` of every row, shape ``(B, m, p)`` (a copy)."""
        return np.swapaxes(self.memory["rbf_weights"], 1, 2).copy()

    def features(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """``h(z)`` for inputs ``(B, n)``: shape ``(B, m)``, entries in ``(0, 1]``."""
        d = (z * self.inverse_scale)[:, None, :] - self.centers
        return np.exp(-sum_last(d * d) * self.inverse_two_b2)

    def output(self, h: NDArray[np.float64]) -> NDArray[np.float64]:
        """``f_hat = W_hat^T h``, shape ``(B, p)``."""
        return sum_last(self.memory["rbf_weights"] * h[:, None, :])

    def adapt(self, h: NDArray[np.float64], s: NDArray[np.float64], gate: NDArray[np.float64]) -> None:
        """One Euler step of the weight law on the rows where ``gate`` is 1 (0 holds them).

        :param h: the basis ``(B, m)`` of this step.
        :param s: the sliding variable ``(B, p)`` of this step.
        :param gate: ``(B,)``, 1.0 to adapt, 0.0 to hold.
        """
        weights = self.memory["rbf_weights"]
        change = s[:, :, None] * h[:, None, :]
        if self.sigma > 0.0:
            change -= self.sigma * weights
        weights += (self.step * gate)[:, None, None] * change
        if self.weight_bound is not None:
            norm = np.sqrt((weights * weights).reshape(weights.shape[0], -1).sum(axis=-1))
            weights *= np.minimum(1.0, self.weight_bound / np.maximum(norm, 1e-300))[:, None, None]
