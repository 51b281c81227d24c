"""How the long-running commands (server, relay, replay, vmc, client) log and stop.

They log lines of ``time level logger: message`` on standard error, and stop
cleanly (their ``finally`` blocks closing sockets and files) on SIGTERM and
on Ctrl-C alike, by setting an event their loop checks.
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
from types import FrameType

LOG_FORMAT = "%(asctime)s %(levelname)s %(name)s: %(message)s"


def log_to_stderr(quiet: bool = False) -> None:
    """INFO lines (WARNING and above when ``quiet``) on standard error."""
    logging.basicConfig(
        level=logging.WARNING if quiet else logging.INFO, format=LOG_FORMAT, stream=sys.stderr
    )


def stop_on_signals(event: threading.Event | None = None) -> threading.Event:
    """``event`` (or a new one), set by SIGTERM and SIGINT from now on (main thread only)."""
    stop = event or threading.Event()

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    return stop
