"""Child processes that never outlive the program that started them.

:class:`ProcessGroup` starts each child in a session (and so a process group)
of its own, so that a terminal's Ctrl-C reaches only the parent, which then
stops the children in order: SIGTERM to every child's group, a bounded wait,
SIGKILL to the groups still alive, and a final wait that reaps them. Stopping
runs from ``with`` blocks, from :func:`atexit` and from SIGTERM/SIGHUP
handlers (:func:`terminate_on_signals`). On Linux every child also asks the
kernel for SIGKILL when its parent dies (``PR_SET_PDEATHSIG``), which covers
the one case no handler sees: the parent itself killed with SIGKILL (the
kernel sends it when the *thread* that started the child ends, so start
children from the main thread).

POSIX only (process groups and signals); the demo it serves runs on Linux and
macOS.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import IO

_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class ExitRecord:
    """How one child ended.

    Attributes:
        name: The name given to :meth:`ProcessGroup.start`.
        pid: Its process id (also its process group id).
        returncode: Its exit status; negative for a signal (``-9`` = SIGKILL).
        killed: True when :meth:`ProcessGroup.stop` had to escalate to SIGKILL.
    """

    name: str
    pid: int
    returncode: int
    killed: bool


class ChildExited(RuntimeError):
    """A child that was meant to keep running exited on its own.

    Attributes:
        name: The child's name.
        returncode: Its exit status.
        log_path: Where its output went, when it went to a file.
    """

    def __init__(self, name: str, returncode: int, log_path: Path | None) -> None:
        where = f" (output in {log_path})" if log_path is not None else ""
        super().__init__(f"{name} exited with status {returncode}{where}")
        self.name = name
        self.returncode = returncode
        self.log_path = log_path


class Terminated(Exception):
    """Raised in the main thread by :func:`terminate_on_signals` on SIGTERM/SIGHUP.

    Attributes:
        signal_number: The signal received.
    """

    def __init__(self, signal_number: int) -> None:
        super().__init__(f"received {signal.Signals(signal_number).name}")
        self.signal_number = signal_number


def _ask_for_death_signal() -> None:
    """In the child, before exec: SIGKILL me when my parent dies (Linux only)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    # The parent may already have died between fork and prctl.
    if os.getppid() == 1:  # pragma: no cover - race window only
        os._exit(1)


def _signal_group(pid: int, signal_number: int) -> None:
    try:
        os.killpg(pid, signal_number)
    except (ProcessLookupError, PermissionError):
        pass


class ProcessGroup:
    """A set of named child processes, each in its own process group.

    Args:
        stop_timeout_s: Seconds :meth:`stop` waits after SIGTERM before it
            sends SIGKILL; must be positive.

    Use it as a context manager; leaving the block stops every child. It is
    also registered with :mod:`atexit` while it has running children.
    """

    def __init__(self, stop_timeout_s: float = 5.0) -> None:
        if not stop_timeout_s > 0.0:
            raise ValueError(f"stop_timeout_s: expected a positive number, got {stop_timeout_s!r}")
        if os.name != "posix":  # pragma: no cover - the demo is POSIX only
            raise RuntimeError("ProcessGroup needs POSIX process groups (Linux or macOS)")
        self.stop_timeout_s = float(stop_timeout_s)
        self._children: dict[str, subprocess.Popen[bytes]] = {}
        self._logs: dict[str, Path | None] = {}
        self._open_files: list[IO[bytes]] = []
        self._registered = False

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    @property
    def names(self) -> tuple[str, ...]:
        """Names of every child started and not yet stopped, in start order."""
        return tuple(self._children)

    def pid(self, name: str) -> int:
        """The process id of child ``name`` (also its process group id)."""
        return self._child(name).pid

    def log_path(self, name: str) -> Path | None:
        """Where child ``name`` writes its output, or None if not to a file."""
        self._child(name)
        return self._logs[name]

    def start(
        self,
        name: str,
        argv: Sequence[str],
        *,
        log_path: Path | None = None,
        env: Mapping[str, str] | None = None,
        cwd: Path | None = None,
    ) -> subprocess.Popen[bytes]:
        """Start ``argv`` as child ``name`` in a new session.

        Args:
            name: A unique name for the child (used in messages).
            argv: The program and its arguments; not run through a shell.
            log_path: File that receives the child's stdout and stderr
                (truncated); None inherits the parent's.
            env: Environment of the child; None inherits the parent's.
            cwd: Working directory of the child; None inherits the parent's.

        Returns:
            The child's Popen object.

        Raises:
            ValueError: ``name`` is already taken or ``argv`` is empty.
        """
        if name in self._children:
            raise ValueError(f"name: expected a name not yet in use, got {name!r}")
        if len(argv) == 0:
            raise ValueError("argv: expected a program and its arguments, got an empty sequence")
        output: IO[bytes] | None = None
        if log_path is not None:
            log_path.parent.mkdir(parents=True, exist_ok=True)
            output = open(log_path, "wb")  # closed in stop()
            self._open_files.append(output)
        process = subprocess.Popen(
            list(argv),
            stdin=subprocess.DEVNULL,
            stdout=output,
            stderr=subprocess.STDOUT if output is not None else None,
            env=dict(env) if env is not None else None,
            cwd=cwd,
            start_new_session=True,
            preexec_fn=_ask_for_death_signal if sys.platform.startswith("linux") else None,
        )
        self._children[name] = process
        self._logs[name] = log_path
        if not self._registered:
            atexit.register(self.stop)
            self._registered = True
        return process

    def returncode(self, name: str) -> int | None:
        """Exit status of child ``name``, or None while it runs."""
        return self._child(name).poll()

    def check_running(self) -> None:
        """Raise :class:`ChildExited` for the first child that has exited."""
        for name, process in self._children.items():
            code = process.poll()
            if code is not None:
                raise ChildExited(name, code, self._logs[name])

    def wait(self, name: str, timeout_s: float) -> int | None:
        """Wait up to ``timeout_s`` seconds for child ``name`` to exit.

        Returns:
            Its exit status, or None if it still runs after the timeout.
        """
        try:
            return self._child(name).wait(timeout=max(0.0, timeout_s))
        except subprocess.TimeoutExpired:
            return None

    def stop(self, names: Sequence[str] | None = None) -> list[ExitRecord]:
        """Stop children (all by default) and reap them; never raises for a dead child.

        SIGTERM goes to each child's whole process group, then after
        ``stop_timeout_s`` SIGKILL to the groups whose leader still runs.

        Args:
            names: Children to stop; None stops all of them.

        Returns:
            One record per stopped child, in start order.
        """
        if names is None:
            chosen = list(self._children)
        else:
            for name in names:
                self._child(name)
            chosen = list(dict.fromkeys(names))
        for name in chosen:
            process = self._children[name]
            if process.poll() is None:
                _signal_group(process.pid, signal.SIGTERM)
        deadline = time.monotonic() + self.stop_timeout_s
        records: list[ExitRecord] = []
        for name in chosen:
            process = self._children[name]
            killed = False
            try:
                process.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                killed = True
                _signal_group(process.pid, signal.SIGKILL)
                process.wait()
            # Anything the child left in its group (its own children) goes too.
            _signal_group(process.pid, signal.SIGKILL)
            records.append(ExitRecord(name, process.pid, int(process.returncode), killed))
            del self._children[name]
        if not self._children:
            for handle in self._open_files:
                handle.close()
            self._open_files.clear()
            if self._registered:
                atexit.unregister(self.stop)
                self._registered = False
        return records

    def _child(self, name: str) -> subprocess.Popen[bytes]:
        try:
            return self._children[name]
        except KeyError:
            known = ", ".join(self._children) or "none"
            raise ValueError(
                f"name: expected one of the running children ({known}), got {name!r}"
            ) from None


def run_captured(argv: Sequence[str], timeout_s: float) -> subprocess.CompletedProcess[str]:
    """Run a short command to completion and capture its output, as text.

    Like :func:`subprocess.run`, but the command gets a process group of its
    own (killed whole on timeout or on any exception here, Ctrl-C included)
    and, on Linux, dies with its parent.

    Args:
        argv: The program and its arguments; not run through a shell.
        timeout_s: Longest run, s; must be positive.

    Raises:
        ValueError: ``argv`` is empty or ``timeout_s`` is not positive.
        subprocess.TimeoutExpired: It ran longer than ``timeout_s`` (it was killed).
    """
    if len(argv) == 0:
        raise ValueError("argv: expected a program and its arguments, got an empty sequence")
    if not timeout_s > 0.0:
        raise ValueError(f"timeout_s: expected a positive number, got {timeout_s!r}")
    process = subprocess.Popen(
        list(argv),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=_ask_for_death_signal if sys.platform.startswith("linux") else None,
    )
    try:
        stdout, stderr = process.communicate(timeout=timeout_s)
    except BaseException:
        _signal_group(process.pid, signal.SIGKILL)
        process.communicate()
        raise
    return subprocess.CompletedProcess(list(argv), int(process.returncode), stdout, stderr)


@contextmanager
def terminate_on_signals(
    signals: Sequence[int] = (signal.SIGTERM, signal.SIGHUP),
) -> Iterator[None]:
    """Turn SIGTERM/SIGHUP into a :class:`Terminated` exception in the main thread.

    So that ``finally`` blocks and context managers (a :class:`ProcessGroup`)
    run when the program is asked to stop, exactly as they do on Ctrl-C
    (KeyboardInterrupt). The previous handlers come back on exit.
    """

    def handler(signal_number: int, frame: FrameType | None) -> None:
        raise Terminated(signal_number)

    previous: dict[int, Callable[[int, FrameType | None], object] | int | None] = {}
    for signal_number in signals:
        previous[signal_number] = signal.signal(signal_number, handler)
    try:
        yield
    finally:
        for signal_number, old in previous.items():
            signal.signal(signal_number, old)


@contextmanager
def signals_ignored(
    signals: Sequence[int] = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP),
) -> Iterator[None]:
    """Ignore these signals while the block runs (a clean-up a second Ctrl-C must not cut).

    Only in the main thread (elsewhere signals cannot be set, and it is a no-op).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {number: signal.signal(number, signal.SIG_IGN) for number in signals}
    try:
        yield
    finally:
        for number, old in previous.items():
            signal.signal(number, old)


def die_with_parent() -> None:
    """For ``subprocess.Popen(preexec_fn=...)``: SIGKILL the child when its parent dies.

    Linux only (``PR_SET_PDEATHSIG``); elsewhere it does nothing. Covers a parent
    killed by SIGKILL, which no ``finally`` or signal handler can.
    """
    _ask_for_death_signal()
