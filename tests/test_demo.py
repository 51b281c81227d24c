"""footfall demo: command lines, probe parsing, waiting, and the whole demo end to end."""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from network_helpers import interruptible

from footfall import demo
from footfall.cli import main
from footfall.demo import (
    OPERATORS,
    DemoOptions,
    client_launch,
    free_base_port,
    has_display,
    options_from_args,
    server_launch,
    streaming_users,
    viewer_launch,
    wait_for_avatars,
)
from footfall.processes import ChildExited, ProcessGroup


def make_options(tmp_path: Path, **changes: object) -> DemoOptions:
    values: dict[str, object] = {
        "seconds": 4.0,
        "out_dir": tmp_path / "out",
        "headless": True,
        "base_port": 6100,
        "python": "/py",
        "startup_timeout_s": 1.0,
    }
    values.update(changes)
    return DemoOptions(**values)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("environ", "platform", "expected"),
    [
        ({}, "linux", False),
        ({"DISPLAY": ":0"}, "linux", True),
        ({"WAYLAND_DISPLAY": "wayland-0"}, "linux", True),
        ({"DISPLAY": ""}, "linux", False),
        ({}, "darwin", True),
        ({}, "win32", True),
    ],
)
def test_has_display(environ, platform, expected):
    assert has_display(environ, platform) is expected


def test_three_operators_with_distinct_users_motions_and_colours():
    assert len(OPERATORS) == 3
    assert len({o.user for o in OPERATORS}) == 3
    assert len({o.source for o in OPERATORS}) == 3
    assert len({o.colour for o in OPERATORS}) == 3


def test_operator_sources_are_synthetic_motions_that_stay_apart():
    sources = pytest.importorskip("footfall.client.sources")
    from footfall.client.tracking import PELVIS

    waists = []
    for operator in OPERATORS:
        recording = sources.load_recording(operator.source)
        assert recording.name in sources.SYNTHETIC_MOTIONS
        waists.append(recording.positions[:, PELVIS, :2])
    # no two avatars walk through each other: waists at least 1 m apart at every instant
    count = min(len(waist) for waist in waists)
    for first in range(len(waists)):
        for second in range(first + 1, len(waists)):
            gaps = np.linalg.norm(waists[first][:count] - waists[second][:count], axis=1)
            assert gaps.min() >= 1.0, (OPERATORS[first].user, OPERATORS[second].user)


def test_command_lines(tmp_path):
    options = make_options(tmp_path)
    server = server_launch(options)
    assert server.argv == (
        "/py",
        "-m",
        "footfall.cli",
        "server",
        "--bind",
        "127.0.0.1",
        "--port",
        "6100",
    )
    assert server.log_path == tmp_path / "out" / "logs" / "server.log"
    client = client_launch(options, OPERATORS[0])
    assert client.name == "client-ada"
    assert client.argv == (
        "/py",
        "-m",
        "footfall.cli",
        "client",
        "--server",
        "127.0.0.1:6100",
        "--user",
        "ada",
        "--source",
        "figure8",
        "--colour",
        "0.10,0.70,0.75",
    )
    viewer = viewer_launch(options)
    assert viewer.argv == (
        "/py",
        "-m",
        "footfall.cli",
        "viewer",
        "--server",
        "127.0.0.1:6100",
        "--headless",
        "--seconds",
        "4",
        "--video",
        str(tmp_path / "out" / "footfall-demo.mp4"),
        "--snapshot",
        str(tmp_path / "out" / "footfall-demo.png"),
    )


def test_window_viewer_has_no_output_files(tmp_path):
    viewer = viewer_launch(make_options(tmp_path, headless=False, seconds=None))
    assert viewer.argv == ("/py", "-m", "footfall.cli", "viewer", "--server", "127.0.0.1:6100")
    timed = viewer_launch(make_options(tmp_path, headless=False, seconds=7.5))
    assert timed.argv[-2:] == ("--seconds", "7.5")


def test_streaming_users_reads_the_probe_report():
    report = {
        "avatars": [
            {"user": "ada", "rate_hz": 99.5, "age_s": 0.01},
            {"user": "ben", "rate_hz": 3.0, "age_s": 0.2},
            {"user": "cleo", "rate_hz": 100, "age_s": 0.0},
            {"rate_hz": 100.0},
            "garbage",
        ],
        "latency_ms": {"p50": 1.0, "p99": 2.0},
    }
    assert streaming_users(report, min_rate_hz=10.0) == {"ada", "cleo"}
    assert streaming_users({"avatars": "nope"}, 10.0) == set()
    assert streaming_users({}, 10.0) == set()


def test_free_base_port_skips_ports_in_use():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        chosen = free_base_port("127.0.0.1", port - 1)
        assert not chosen <= port <= chosen + 2


def test_options_validation_messages(tmp_path):
    with pytest.raises(ValueError) as raised:
        make_options(tmp_path, seconds=0.0)
    assert str(raised.value) == "seconds: expected a positive number, got 0.0"
    with pytest.raises(ValueError) as raised:
        make_options(tmp_path, base_port=70000)
    assert str(raised.value) == "base_port: expected 1..65533, got 70000"
    with pytest.raises(ValueError) as raised:
        make_options(tmp_path, startup_timeout_s=0.0)
    assert str(raised.value) == "startup_timeout_s: expected a positive number, got 0.0"


def parse(arguments: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    demo.add_arguments(parser)
    return parser.parse_args(arguments)


def test_options_from_args_goes_headless_without_a_display():
    options = options_from_args(parse([]), environ={})
    assert options.headless and options.viewer
    assert options.seconds == demo.DEFAULT_HEADLESS_SECONDS
    assert options.out_dir == Path("footfall-demo-out")


def test_options_from_args_with_a_display_runs_until_closed():
    options = options_from_args(parse(["--out", "x"]), environ={"DISPLAY": ":1"})
    assert not options.headless and options.seconds is None and options.out_dir == Path("x")
    forced = options_from_args(parse(["--headless", "--seconds", "2"]), environ={"DISPLAY": ":1"})
    assert forced.headless and forced.seconds == 2.0


def test_no_viewer_without_seconds_runs_until_interrupted():
    options = options_from_args(parse(["--no-viewer"]), environ={})
    assert not options.viewer and options.seconds is None


def test_bad_seconds_exit_2(capsys):
    assert main(["demo", "--seconds", "-1"]) == 2
    assert capsys.readouterr().err == (
        "footfall demo: seconds: expected a positive number, got -1.0\n"
    )


def test_help_explains_the_demo(capsys):
    with pytest.raises(SystemExit) as raised:
        main(["demo", "--help"])
    assert raised.value.code == 0
    out = capsys.readouterr().out
    for option in ("--seconds", "--out", "--headless", "--no-viewer", "--port"):
        assert option in out


class FakeProbe:
    """Reports a growing set of avatars, one more per call."""

    def __init__(self, users: list[str]) -> None:
        self.users = users
        self.calls = 0

    def __call__(self, argv, timeout_s):
        self.calls += 1
        assert argv[-6:] == ("probe", "--server", "127.0.0.1:6100", "--seconds", "0", "--json")
        return {"avatars": [{"user": u, "rate_hz": 100.0} for u in self.users[: self.calls]]}


def test_wait_for_avatars_returns_once_every_user_streams(tmp_path):
    said: list[str] = []
    probe = FakeProbe(["ada", "ben", "cleo"])
    with ProcessGroup() as group:
        group.start("server", ["sleep", "60"])
        options = make_options(tmp_path, startup_timeout_s=30.0)
        report = wait_for_avatars(
            options, group, {"ada", "ben", "cleo"}, probe=probe, say=said.append
        )
    assert probe.calls == 3
    assert said == ["  ada is streaming", "  ben is streaming", "  cleo is streaming"]
    assert len(report["avatars"]) == 3  # type: ignore[arg-type]


def test_wait_for_avatars_times_out_naming_the_missing(tmp_path):
    options = make_options(tmp_path, startup_timeout_s=0.3)
    with ProcessGroup() as group, pytest.raises(TimeoutError) as raised:
        wait_for_avatars(options, group, {"ada", "ben"}, probe=FakeProbe(["ada"]), say=print)
    assert str(raised.value) == (
        f"avatars not streaming after 0.3 s: ben (logs in {tmp_path / 'out' / 'logs'})"
    )


def test_wait_for_avatars_stops_when_a_child_exits(tmp_path):
    options = make_options(tmp_path, startup_timeout_s=30.0)
    with ProcessGroup() as group:
        group.start("server", ["sh", "-c", "exit 7"])
        assert group.wait("server", timeout_s=10.0) == 7
        with pytest.raises(ChildExited) as raised:
            wait_for_avatars(options, group, {"ada"}, probe=FakeProbe([]), say=print)
    assert raised.value.returncode == 7


# --- the whole demo, as a user runs it: real server, clients, viewer, probe ---------------

DEMO_TIMEOUT_S = 300.0


def demo_processes(port: int) -> dict[int, str]:
    """Live footfall processes (not zombies) that belong to the demo on ``port``."""
    found: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        words = [word.decode(errors="replace") for word in argv]
        if state == "Z" or "footfall.cli" not in words or "demo" in words:
            continue
        if f"127.0.0.1:{port}" in words or ("--port" in words and str(port) in words):
            found[int(entry.name)] = " ".join(words)
    return found


def wait_for_no_demo_processes(port: int, timeout_s: float = 20.0) -> dict[int, str]:
    deadline = time.monotonic() + timeout_s
    while (left := demo_processes(port)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


def demo_argv(*arguments: str) -> list[str]:
    return [sys.executable, "-m", "footfall.cli", "demo", *arguments]


def test_headless_demo_renders_a_video_and_a_snapshot_and_leaves_nothing_running(tmp_path):
    from PIL import Image

    port = free_base_port("127.0.0.1", 17570)
    out = tmp_path / "demo"
    result = subprocess.run(
        demo_argv("--headless", "--seconds", "3", "--out", str(out), "--port", str(port)),
        capture_output=True,
        text=True,
        timeout=DEMO_TIMEOUT_S,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    video, snapshot = out / "footfall-demo.mp4", out / "footfall-demo.png"
    assert f"video:    {video.resolve()}" in result.stdout
    assert f"snapshot: {snapshot.resolve()}" in result.stdout
    assert video.stat().st_size > 0
    assert Image.open(snapshot).size == (1280, 720)
    for name in ("server", "client-ada", "client-ben", "client-cleo", "viewer"):
        assert (out / "logs" / f"{name}.log").exists()
    assert wait_for_no_demo_processes(port) == {}


@pytest.mark.parametrize("signal_number", [signal.SIGINT, signal.SIGKILL])
def test_a_stopped_demo_leaves_no_process_behind(tmp_path, signal_number):
    port = free_base_port("127.0.0.1", 17600 + 10 * int(signal_number))
    demo_process = subprocess.Popen(
        demo_argv("--no-viewer", "--out", str(tmp_path / "demo"), "--port", str(port)),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=tmp_path,
        start_new_session=True,
        preexec_fn=interruptible,
    )
    assert demo_process.stdout is not None
    lines: list[str] = []
    try:
        # readline() blocks, so bound the wait by the demo's own start-up timeout
        # (it exits non-zero by itself when the avatars do not stream in time).
        for line in demo_process.stdout:
            lines.append(line)
            if line.startswith("streaming"):
                break
        assert lines and lines[-1].startswith("streaming"), "".join(lines)
        children = demo_processes(port)
        assert len(children) == 4, children  # server and three clients
        demo_process.send_signal(signal_number)
        code = demo_process.wait(timeout=60)
        assert code == (130 if signal_number == signal.SIGINT else -signal.SIGKILL)
        assert wait_for_no_demo_processes(port) == {}
        if signal_number == signal.SIGINT:
            rest = demo_process.stdout.read()
            assert "interrupted; every demo process stopped" in rest
    finally:
        if demo_process.poll() is None:
            os.killpg(demo_process.pid, signal.SIGKILL)
            demo_process.wait(timeout=30)
        demo_process.stdout.close()
