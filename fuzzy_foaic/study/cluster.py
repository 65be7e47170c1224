"""Joining a Ray cluster with a bounded wait: ``--address HOST:PORT`` probed before Ray is asked.

``ray.init(address=HOST:PORT)`` with nothing listening retries for minutes and does not end on
SIGINT. :func:`wait_for_cluster` first opens a TCP connection to the address (every 0.5 s, each
try at most 0.5 s, so a SIGINT ends the wait within a second) until ``--connect-timeout``
seconds have passed; then a one-line :class:`ClusterUnreachable` (exit status 2). ``auto`` (the
address of the cluster started on this machine) is left to Ray. Something that answers on the
port but is no Ray cluster is not caught here.
"""

from __future__ import annotations

import argparse
import socket
import time

from .._options import seconds_option
from ..scenario import ScenarioError

CONNECT_TIMEOUT_S = 30.0
"""Default of ``--connect-timeout`` [s]."""

CONNECT_TIMEOUT_MAX_S = 3600.0
"""The longest ``--connect-timeout`` [s]."""

_TRY_S = 0.5
"""One connection attempt, and the pause between two [s]."""


class ClusterUnreachable(ScenarioError):
    """No Ray cluster answered at ``--address`` within ``--connect-timeout``."""


connect_timeout_option = seconds_option(CONNECT_TIMEOUT_MAX_S)
"""``--connect-timeout``: seconds in ``(0, CONNECT_TIMEOUT_MAX_S]``."""


def add_connect_timeout(parser: argparse.ArgumentParser) -> None:
    """Add ``--connect-timeout SECONDS`` to a command that takes ``--address``."""
    parser.add_argument(
        "--connect-timeout",
        type=connect_timeout_option,
        default=CONNECT_TIMEOUT_S,
        metavar="SECONDS",
        help=f"with --address HOST:PORT: how long to wait for the cluster to answer (default {CONNECT_TIMEOUT_S:g} s)",
    )


def host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of ``HOST:PORT`` or ``ray://HOST:PORT``; ``None`` for ``auto`` or an
    address without a port (left to Ray). A port that is no number in 1..65535 is a one-line error."""
    text = address[len("ray://") :] if address.startswith("ray://") else address
    if address == "auto" or ":" not in text:
        return None
    host, _, port = text.rpartition(":")
    host = host.strip("[]")
    if not port.isdigit() or not 1 <= int(port) <= 65535 or not host:
        raise ScenarioError(f"--address {address}: expected auto, HOST:PORT or ray://HOST:PORT (a port in 1..65535)")
    return host, int(port)


def wait_for_cluster(address: str | None, timeout_s: float = CONNECT_TIMEOUT_S) -> None:
    """Return once something answers at ``address`` (:func:`host_port`), or raise
    :class:`ClusterUnreachable` after ``timeout_s`` seconds. A SIGINT (the CLI's handler raises)
    ends the wait at once: every step is at most :data:`_TRY_S` long."""
    target = host_port(address) if address else None
    if target is None:
        return
    deadline = time.monotonic() + timeout_s
    while True:
        left = deadline - time.monotonic()
        try:
            with socket.create_connection(target, timeout=max(0.05, min(_TRY_S, left))):
                return
        except OSError:
            pass
        left = deadline - time.monotonic()
        if left <= 0:
            raise ClusterUnreachable(f"--address {address}: no Ray cluster answered within {timeout_s:g} s")
        time.sleep(min(_TRY_S, left))
