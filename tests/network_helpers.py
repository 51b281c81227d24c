"""Shared pieces of the network tests: free ports, footfall subprocesses, waiting."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Protocol, TypeVar

import pytest

REPO = Path(__file__).resolve().parents[1]


def free_base_port() -> int:
    """A random base port P with P, P+1 and P+2 free on 127.0.0.1."""
    for _ in range(50):
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            base = probe.getsockname()[1]
        if base > 65000:
            continue
        try:
            holders = []
            for port in (base, base + 1, base + 2):
                holder = socket.socket()
                holders.append(holder)
                holder.bind(("127.0.0.1", port))
        except OSError:
            continue
        finally:
            for holder in holders:
                holder.close()
        return base
    raise RuntimeError("no free port triple found")


class Processes:
    """Starts ``footfall`` subprocesses and kills every one at teardown."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.started: list[subprocess.Popen] = []

    def start(self, *arguments: str, name: str) -> subprocess.Popen:
        log = (self.log_dir / f"{name}.log").open("wb")
        process = subprocess.Popen(
            [sys.executable, "-m", "footfall.cli", *arguments],
            cwd=REPO,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        process.log_path = self.log_dir / f"{name}.log"  # type: ignore[attr-defined]
        self.started.append(process)
        return process

    def log(self, process: subprocess.Popen) -> str:
        return Path(process.log_path).read_text(errors="replace")  # type: ignore[attr-defined]

    def kill(self, process: subprocess.Popen, sig: int = signal.SIGKILL) -> None:
        if process.poll() is None:
            os.killpg(process.pid, sig)
        process.wait(timeout=10)

    def close(self) -> None:
        for process in self.started:
            if process.poll() is None:
                try:
                    os.killpg(process.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:  # pragma: no cover
                pass

    def __enter__(self) -> Processes:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def wait_for(
    predicate: Callable[[], Any], timeout_s: float, what: str, step_s: float = 0.05
) -> Any:
    """Poll ``predicate`` until truthy; fail the test with ``what`` after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(step_s)
    pytest.fail(f"timed out after {timeout_s} s waiting for {what}")


class _Closable(Protocol):
    def close(self) -> None: ...


SourceT = TypeVar("SourceT", bound=_Closable)


@contextmanager
def with_udp_sender(source: SourceT) -> Iterator[tuple[SourceT, socket.socket]]:
    """A live source and a UDP socket to send it datagrams; both closed at the end."""
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        yield source, sender
    finally:
        sender.close()
        source.close()


def frames_until_lost(source: Any, limit: int = 200) -> list[Any]:
    """A live source's frames up to the first one flagged ``LOST`` (at most ``limit``).

    Fails the test unless the last is ``LOST`` and ``STALLED`` and the first
    ``STALLED`` one is not yet ``LOST`` (a stall is flagged before the loss).
    """
    from footfall.client.tracking import FrameFlag

    seen = []
    for frame in source.frames():
        seen.append(frame)
        if frame.flags & FrameFlag.LOST or len(seen) >= limit:
            break
    flags = [frame.flags for frame in seen]
    if not (flags[-1] & FrameFlag.LOST and flags[-1] & FrameFlag.STALLED):
        pytest.fail(f"no frame flagged LOST and STALLED in {len(seen)} frames: {flags}")
    first_stalled = next(k for k, f in enumerate(flags) if f & FrameFlag.STALLED)
    if flags[first_stalled] & FrameFlag.LOST:
        pytest.fail(f"LOST without a STALLED frame before it: {flags}")
    return seen


def interruptible() -> None:
    """``preexec_fn`` for a child that must see Ctrl-C: SIGINT at its default disposition.

    A shell without job control starts background commands with SIGINT
    ignored, and a Python started so never raises KeyboardInterrupt: a suite
    launched as ``cmd &`` from a script would see Ctrl-C tests hang.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)
