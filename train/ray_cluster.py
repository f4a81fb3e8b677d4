"""Connecting to Ray: a local Ray started in this process, or an existing cluster.

``mecanum-sweep`` and ``mecanum-tune`` call :func:`check_address` while checking their input (so
that an unreachable cluster is reported before anything runs) and :func:`start_ray` when they
start. A cluster is started with ``ray start --head`` on one machine and ``ray start
--address HEAD:6379`` on the others; ``--address HEAD:6379`` (or ``ray://HEAD:10001`` through Ray
Client, or ``auto`` on a node of the cluster) points a command at it.
"""

from __future__ import annotations

import re
import socket
from typing import Any

__all__ = ["check_address", "start_ray", "trial_error"]

#: s to wait for the cluster's head to accept a connection.
CONNECT_TIMEOUT = 5.0


def check_address(address: str | None) -> None:
    """Check that a Ray cluster's head accepts TCP connections at ``address``.

    ``None`` (start a local Ray) and ``"auto"`` (the cluster this node belongs to, found by Ray)
    are not checked here.

    :raises ValueError: a malformed address, or nothing listening there.
    """
    if address is None or address == "auto":
        return
    target = address.removeprefix("ray://")
    host, _, port = target.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--address must be HOST:PORT, ray://HOST:PORT or auto, got {address!r}")
    try:
        with socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT):
            pass
    except OSError as error:
        raise ValueError(f"cannot reach a Ray cluster at {address}: {error}") from error


def start_ray(address: str | None, num_cpus: int | None = None) -> None:
    """Connect to the cluster at ``address``, or start a local Ray (``num_cpus`` CPUs, default all).

    Does nothing if Ray is already running in this process. Every node of a cluster needs this
    package installed (``pip install "mecanum-track[sweep]"``): the trials import it.

    :raises ValueError: see :func:`check_address`.
    """
    import ray

    if ray.is_initialized():
        return
    check_address(address)
    kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": True}
    if address is None:
        kwargs["num_cpus"] = num_cpus
    else:
        kwargs["address"] = address
    ray.init(**kwargs)


def trial_error(error: BaseException) -> str:
    """The line of a failed trial's error that names the exception (Ray wraps the worker's traceback)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    named = [line for line in lines if re.match(r"^[\w.]+(Error|Exception)\b", line)]
    return (named or lines or [type(error).__name__])[-1]
