"""What the command lines share: the env options of ``mecanum-eval`` and ``mecanum-paper``."""

from __future__ import annotations

import argparse
from typing import Any

from mecanum_gym.metrics import DEFAULT_SETTLE_TIME

__all__ = ["add_env_options", "env_arguments"]


def env_arguments(control_period: float | None, duration: float | None) -> dict[str, Any]:
    """The env arguments of the command line options that were given."""
    kwargs: dict[str, Any] = {}
    if control_period is not None:
        kwargs["control_period"] = control_period
    if duration is not None:
        kwargs["duration"] = duration
    return kwargs


def add_env_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--control-period``, ``--duration`` and ``--settle-time`` to ``parser``."""
    parser.add_argument("--control-period", type=float, default=None, help="s between actions (default 0.01)")
    parser.add_argument(
        "--duration", type=float, default=None, help="episode length, s (default: the scenario's)"
    )
    parser.add_argument(
        "--settle-time",
        type=float,
        default=DEFAULT_SETTLE_TIME,
        help=f"settled_rmse leaves out t < this, s (default {DEFAULT_SETTLE_TIME:g})",
    )
