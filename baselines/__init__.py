"""Scripted controllers for ``MecanumTrack-v0``: the paper's PID, SMC and NNASMC, and ADRC and MPC.

Each controller is a kinematic outer loop on the pose (:mod:`baselines.outer_loop`, shared) and an
inner loop on the wheel speeds: :mod:`baselines.pid`, :mod:`baselines.smc` (eq. (17)),
:mod:`baselines.nnasmc` (eqs. (18)-(23)), :mod:`baselines.adrc` (an extended state observer and
a PD law) or :mod:`baselines.mpc` (model predictive control solved by OSQP). Each takes beliefs
about the loop's delays as options (:mod:`baselines.predictor`). They take from the env only the
nominal robot, the control period and the torque limit, then see only observations, and speak
Stable-Baselines3's ``predict`` interface, batched (:mod:`baselines.policy`)::

    import gymnasium as gym
    import mecanum_gym
    import baselines

    env = gym.make("MecanumTrack-v0", scenario="paper")
    policy = baselines.make("nnasmc", env)
    obs, info = env.reset(seed=0)
    action, _ = policy.predict(obs, episode_start=True)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from baselines.adrc import ADRCPolicy
from baselines.mpc import MPCPolicy
from baselines.nnasmc import NNASMCPolicy
from baselines.options import resolve_options
from baselines.pid import PIDPolicy
from baselines.policy import ControlContext, ScriptedPolicy, control_context
from baselines.smc import SMCPolicy

__all__ = [
    "CONTROLLERS",
    "PAPER_CONTROLLERS",
    "ADRCPolicy",
    "ControlContext",
    "MPCPolicy",
    "NNASMCPolicy",
    "PIDPolicy",
    "SMCPolicy",
    "ScriptedPolicy",
    "check_options",
    "control_context",
    "make",
    "policy_class",
]

_POLICIES: dict[str, type[ScriptedPolicy]] = {
    "pid": PIDPolicy,
    "smc": SMCPolicy,
    "nnasmc": NNASMCPolicy,
    "adrc": ADRCPolicy,
    "mpc": MPCPolicy,
}

#: The controllers' names: the paper's three, weakest first as the paper ranks them, then the
#: comparators a control engineer would build.
CONTROLLERS: tuple[str, ...] = tuple(_POLICIES)

#: The paper's three controllers (``mecanum-paper`` reproduces their experiment).
PAPER_CONTROLLERS: tuple[str, ...] = ("pid", "smc", "nnasmc")


def check_options(name: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """The effective options of the controller ``name`` for ``options``, without building it.

    :raises ValueError: an unknown name or option, or a bad option value.
    """
    if name not in _POLICIES:
        raise ValueError(f"unknown controller {name!r}; known: {list(CONTROLLERS)}")
    return resolve_options(name, _POLICIES[name].declared_options, options)


def policy_class(name: str) -> type[ScriptedPolicy]:
    """The class of the controller ``name``.

    :raises ValueError: an unknown name.
    """
    if name not in _POLICIES:
        raise ValueError(f"unknown controller {name!r}; known: {list(CONTROLLERS)}")
    return _POLICIES[name]


def make(name: str, env: Any, **options: Any) -> ScriptedPolicy:
    """Build a scripted controller for an env.

    :param name: one of :data:`CONTROLLERS`.
    :param env: a MecanumTrack env, vector env, or a wrapper of one.
    :param options: the controller's options (see its class).
    :raises ValueError: an unknown name or option, a bad option value, or an env the controllers
        do not know.
    """
    if name not in _POLICIES:
        raise ValueError(f"unknown controller {name!r}; known: {list(CONTROLLERS)}")
    return _POLICIES[name](env, **options)
