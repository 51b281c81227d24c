"""ProcessGroup and terminate_on_signals with real subprocesses (sleep, sh, python)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from network_helpers import interruptible

from footfall.processes import (
    ChildExited,
    ProcessGroup,
    Terminated,
    run_captured,
    terminate_on_signals,
)

REPO_ROOT = Path(__file__).resolve().parents[1]


def alive(pid: int) -> bool:
    """True while ``pid`` exists and is not a zombie (zombies may wait for a reaper)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def wait_gone(pid: int, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if not alive(pid):
            return True
        time.sleep(0.02)
    return not alive(pid)


def wait_for_file(path: Path, timeout_s: float = 10.0) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().endswith("\n"):
            return path.read_text()
        time.sleep(0.02)
    raise AssertionError(f"{path} was not written within {timeout_s} s")


IGNORE_TERM_AND_SLEEP = (
    "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); "
    "print('ready', flush=True); time.sleep(60)"
)


def test_stop_terminates_every_child_and_reaps_it():
    with ProcessGroup(stop_timeout_s=5.0) as group:
        first = group.start("first", ["sleep", "60"])
        second = group.start("second", ["sleep", "60"])
        assert group.names == ("first", "second")
        assert group.returncode("first") is None
        records = group.stop()
    assert [(r.name, r.returncode, r.killed) for r in records] == [
        ("first", -signal.SIGTERM, False),
        ("second", -signal.SIGTERM, False),
    ]
    assert group.names == ()
    assert not alive(first.pid) and not alive(second.pid)


def test_each_child_leads_its_own_process_group():
    with ProcessGroup() as group:
        child = group.start("sleeper", ["sleep", "60"])
        assert os.getpgid(child.pid) == child.pid
        assert os.getpgid(child.pid) != os.getpgid(0)
        assert group.pid("sleeper") == child.pid


def test_child_that_ignores_sigterm_is_killed_after_the_timeout(tmp_path):
    log = tmp_path / "stubborn.log"
    group = ProcessGroup(stop_timeout_s=0.5)
    child = group.start("stubborn", [sys.executable, "-c", IGNORE_TERM_AND_SLEEP], log_path=log)
    wait_for_file(log)
    (record,) = group.stop()
    assert (record.returncode, record.killed) == (-signal.SIGKILL, True)
    assert not alive(child.pid)


def test_grandchildren_in_the_group_are_killed_too(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    script = textwrap.dedent(
        f"""
        import subprocess, sys, time
        child = subprocess.Popen([sys.executable, "-c", {IGNORE_TERM_AND_SLEEP!r}])
        open({str(pid_file)!r}, "w").write(f"{{child.pid}}\\n")
        time.sleep(60)
        """
    )
    group = ProcessGroup(stop_timeout_s=5.0)
    group.start("parent", [sys.executable, "-c", script])
    grandchild = int(wait_for_file(pid_file))
    (record,) = group.stop()
    # The leader exits on SIGTERM; the grandchild ignores it and still goes.
    assert (record.returncode, record.killed) == (-signal.SIGTERM, False)
    assert wait_gone(grandchild)


def test_output_goes_to_the_log_file(tmp_path):
    log = tmp_path / "logs" / "echo.log"
    group = ProcessGroup()
    group.start("echo", ["sh", "-c", "echo out; echo err >&2"], log_path=log)
    assert group.wait("echo", timeout_s=10.0) == 0
    assert group.log_path("echo") == log
    group.stop()
    assert log.read_text().split() == ["out", "err"]


def test_check_running_reports_the_child_that_exited(tmp_path):
    log = tmp_path / "fails.log"
    with ProcessGroup() as group:
        group.start("sleeper", ["sleep", "60"])
        group.start("fails", ["sh", "-c", "exit 3"], log_path=log)
        assert group.wait("fails", timeout_s=10.0) == 3
        with pytest.raises(ChildExited) as raised:
            group.check_running()
    assert str(raised.value) == f"fails exited with status 3 (output in {log})"
    assert (raised.value.name, raised.value.returncode) == ("fails", 3)


def test_wait_returns_none_while_the_child_runs():
    with ProcessGroup() as group:
        group.start("sleeper", ["sleep", "60"])
        assert group.wait("sleeper", timeout_s=0.05) is None


def test_stop_of_some_children_leaves_the_others_running():
    with ProcessGroup() as group:
        group.start("a", ["sleep", "60"])
        kept = group.start("b", ["sleep", "60"])
        (record,) = group.stop(["a"])
        assert record.name == "a"
        assert group.names == ("b",)
        assert alive(kept.pid)
    assert not alive(kept.pid)


def test_stop_twice_is_harmless():
    group = ProcessGroup()
    group.start("sleeper", ["sleep", "60"])
    assert len(group.stop()) == 1
    assert group.stop() == []


def test_input_errors_name_the_parameter():
    with pytest.raises(ValueError) as raised:
        ProcessGroup(stop_timeout_s=0.0)
    assert str(raised.value) == "stop_timeout_s: expected a positive number, got 0.0"
    with ProcessGroup() as group:
        with pytest.raises(ValueError) as raised:
            group.start("empty", [])
        assert str(raised.value) == (
            "argv: expected a program and its arguments, got an empty sequence"
        )
        group.start("sleeper", ["sleep", "60"])
        with pytest.raises(ValueError) as raised:
            group.start("sleeper", ["sleep", "60"])
        assert str(raised.value) == "name: expected a name not yet in use, got 'sleeper'"
        with pytest.raises(ValueError) as raised:
            group.returncode("nobody")
        assert str(raised.value) == (
            "name: expected one of the running children (sleeper), got 'nobody'"
        )


PARENT_SCRIPT = textwrap.dedent(
    """
    import sys, time
    from footfall.processes import ProcessGroup, terminate_on_signals
    with terminate_on_signals(), ProcessGroup(stop_timeout_s=5.0) as group:
        child = group.start("sleeper", ["sleep", "60"])
        try:
            print(child.pid, flush=True)  # inside the try: the test signals once it reads this
            time.sleep(60)
        except KeyboardInterrupt:
            print("interrupted", flush=True)
            raise SystemExit(130)
    """
)


def start_parent() -> tuple[subprocess.Popen[str], int]:
    parent = subprocess.Popen(
        [sys.executable, "-c", PARENT_SCRIPT],
        stdout=subprocess.PIPE,
        text=True,
        cwd=REPO_ROOT,
        start_new_session=True,
        preexec_fn=interruptible,
    )
    assert parent.stdout is not None
    line = parent.stdout.readline()
    return parent, int(line)


@pytest.mark.parametrize("signal_number", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_a_stopped_parent_takes_its_children_with_it(signal_number):
    parent, child_pid = start_parent()
    try:
        assert alive(child_pid)
        parent.send_signal(signal_number)
        parent.wait(timeout=20)
        assert wait_gone(child_pid)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait(timeout=10)
        assert parent.stdout is not None
        parent.stdout.close()
    # Ctrl-C takes the KeyboardInterrupt path; SIGTERM/SIGHUP end in a traceback-free
    # Terminated exception escaping the script (status 1).
    assert parent.returncode == (130 if signal_number == signal.SIGINT else 1)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")
def test_children_die_with_a_parent_killed_by_sigkill():
    parent, child_pid = start_parent()
    try:
        parent.kill()
        parent.wait(timeout=10)
        assert wait_gone(child_pid)
    finally:
        assert parent.stdout is not None
        parent.stdout.close()


def test_terminate_on_signals_raises_and_restores_the_handler():
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Terminated) as raised, terminate_on_signals():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
    assert raised.value.signal_number == signal.SIGTERM
    assert str(raised.value) == "received SIGTERM"
    assert signal.getsignal(signal.SIGTERM) is before


def test_run_captured_returns_output_and_status():
    result = run_captured(["sh", "-c", "echo out; echo err >&2; exit 4"], timeout_s=10.0)
    assert (result.returncode, result.stdout, result.stderr) == (4, "out\n", "err\n")


def test_run_captured_kills_the_whole_group_on_timeout(tmp_path):
    pid_file = tmp_path / "grandchild.pid"
    script = f"sleep 60 & echo $! > {pid_file}; wait"
    with pytest.raises(subprocess.TimeoutExpired):
        run_captured(["sh", "-c", script], timeout_s=0.5)
    assert wait_gone(int(wait_for_file(pid_file)))


def test_run_captured_input_errors():
    with pytest.raises(ValueError) as raised:
        run_captured([], timeout_s=1.0)
    assert str(raised.value) == "argv: expected a program and its arguments, got an empty sequence"
    with pytest.raises(ValueError) as raised:
        run_captured(["true"], timeout_s=-1.0)
    assert str(raised.value) == "timeout_s: expected a positive number, got -1.0"


def test_signals_ignored_holds_off_sigterm_inside_terminate_on_signals():
    # the soak's clean-up (a compose stack's `down`) must survive a second SIGTERM
    from footfall.processes import signals_ignored

    with terminate_on_signals():
        with signals_ignored():
            os.kill(os.getpid(), signal.SIGTERM)  # ignored: no Terminated here
            time.sleep(0.05)
        with pytest.raises(Terminated):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
