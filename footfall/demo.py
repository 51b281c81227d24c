"""``footfall demo``: a master server, three operators and a viewer on this machine.

Every part runs as its own ``footfall`` subprocess, exactly as a team would
run them on separate machines (``footfall server``, ``footfall client``,
``footfall viewer``, with ``footfall probe`` to wait for them), each in a
process group of its own under one :class:`footfall.processes.ProcessGroup`:
Ctrl-C, SIGTERM, SIGHUP, an error or the end of the run stop them all, and
on Linux none outlives even a ``kill -9`` of the demo.

With a display the viewer opens its window and the demo runs until the
window is closed (or ``--seconds`` pass); without one (or with
``--headless``) the viewer renders a video and a snapshot into ``--out`` and
the demo prints where they are.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from footfall.processes import (
    ChildExited,
    ProcessGroup,
    Terminated,
    run_captured,
    terminate_on_signals,
)


@dataclass(frozen=True)
class Operator:
    """One demo operator: a user name, a synthetic motion and a colour.

    Attributes:
        user: User name shown by the viewer and the probe.
        source: Tracking source spec for ``footfall client --source``.
        motion: What the operator does, for the printed summary.
        colour: RGB in [0, 1], distinct per operator.
    """

    user: str
    source: str
    motion: str
    colour: tuple[float, float, float]


OPERATORS: tuple[Operator, ...] = (
    Operator("ada", "figure8", "walks a double loop", (0.10, 0.70, 0.75)),
    Operator(
        "ben", "synthetic:standing?y=2.5", "stands at a bench working with the hands",
        (0.25, 0.35, 0.95),
    ),
    Operator(
        "cleo", "synthetic:figure8-height?y=-2.5", "walks a double loop with squats",
        (0.85, 0.30, 0.75),
    ),
)
"""The three operators of the demo (and of docker-compose.yml): teal, blue and
magenta, hues apart from each other and from the viewer's overlays (green and
red support polygons, yellow ZMP). Their motions stand 2.5 m apart (the
double loop is 4 m x 2 m), so no two avatars walk through each other."""

DEFAULT_OUT = Path("footfall-demo-out")
DEFAULT_HEADLESS_SECONDS = 10.0
DEFAULT_BASE_PORT = 5570
"""The servers' default base port (footfall.server.transport.DEFAULT_PORT); the demo
moves to the next free one when another server already uses it."""


@dataclass(frozen=True)
class DemoOptions:
    """What to run.

    Attributes:
        seconds: How long the viewer runs (headless: the video length), s;
            None with a window means until it is closed.
        out_dir: Folder for the video, the snapshot and the logs.
        headless: Render to files instead of opening a window.
        viewer: Start a viewer at all (False: server and clients only, until
            Ctrl-C or ``seconds``).
        host: Address the server binds and everyone connects to.
        base_port: The server's base port (it uses this and the next two).
        python: Interpreter that runs the ``footfall`` subprocesses.
        startup_timeout_s: Longest wait for the server and the avatars, s.
    """

    seconds: float | None
    out_dir: Path
    headless: bool
    viewer: bool = True
    host: str = "127.0.0.1"
    base_port: int = DEFAULT_BASE_PORT
    python: str = sys.executable
    startup_timeout_s: float = 90.0

    def __post_init__(self) -> None:
        if self.seconds is not None and not self.seconds > 0.0:
            raise ValueError(f"seconds: expected a positive number, got {self.seconds!r}")
        if not 1 <= self.base_port <= 65533:
            raise ValueError(f"base_port: expected 1..65533, got {self.base_port!r}")
        if not self.startup_timeout_s > 0.0:
            raise ValueError(
                f"startup_timeout_s: expected a positive number, got {self.startup_timeout_s!r}"
            )

    @property
    def server(self) -> str:
        """``HOST:PORT`` for ``--server``."""
        return f"{self.host}:{self.base_port}"

    @property
    def video_path(self) -> Path:
        """Where the headless viewer writes its video."""
        return self.out_dir / "footfall-demo.mp4"

    @property
    def snapshot_path(self) -> Path:
        """Where the headless viewer writes its snapshot."""
        return self.out_dir / "footfall-demo.png"

    @property
    def log_dir(self) -> Path:
        """One log file per process."""
        return self.out_dir / "logs"


@dataclass(frozen=True)
class Launch:
    """One subprocess of the demo: a name, its command line, its log file."""

    name: str
    argv: tuple[str, ...]
    log_path: Path


def has_display(environ: Mapping[str, str], platform: str = sys.platform) -> bool:
    """True where a window can open: macOS/Windows, or X11/Wayland on Linux."""
    if platform == "darwin" or platform.startswith("win"):
        return True
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def footfall_command(options: DemoOptions, *arguments: str) -> tuple[str, ...]:
    """``python -m footfall.cli ARGUMENTS``, so the demo needs no console script on PATH."""
    return (options.python, "-m", "footfall.cli", *arguments)


def colour_argument(colour: tuple[float, float, float]) -> str:
    """A colour as ``R,G,B`` for ``footfall client --colour``."""
    return ",".join(f"{component:.2f}" for component in colour)


def server_launch(options: DemoOptions) -> Launch:
    """The master server."""
    argv = footfall_command(
        options, "server", "--bind", options.host, "--port", str(options.base_port)
    )
    return Launch("server", argv, options.log_dir / "server.log")


def client_launch(options: DemoOptions, operator: Operator) -> Launch:
    """One operator's client."""
    argv = footfall_command(
        options,
        "client",
        "--server",
        options.server,
        "--user",
        operator.user,
        "--source",
        operator.source,
        "--colour",
        colour_argument(operator.colour),
    )
    return Launch(f"client-{operator.user}", argv, options.log_dir / f"client-{operator.user}.log")


def viewer_launch(options: DemoOptions) -> Launch:
    """The viewer: a window, or headless rendering of a video and a snapshot."""
    arguments = ["viewer", "--server", options.server]
    if options.headless:
        seconds = options.seconds if options.seconds is not None else DEFAULT_HEADLESS_SECONDS
        arguments += [
            "--headless",
            "--seconds",
            f"{seconds:g}",
            "--video",
            str(options.video_path),
            "--snapshot",
            str(options.snapshot_path),
        ]
    elif options.seconds is not None:
        arguments += ["--seconds", f"{options.seconds:g}"]
    return Launch("viewer", footfall_command(options, *arguments), options.log_dir / "viewer.log")


def probe_command(options: DemoOptions) -> tuple[str, ...]:
    """``footfall probe --json`` against the demo's server (counters only, no listening)."""
    return footfall_command(
        options, "probe", "--server", options.server, "--seconds", "0", "--json"
    )


def streaming_users(report: Mapping[str, object], min_rate_hz: float) -> set[str]:
    """Users of a ``footfall probe --json`` report that stream at ``min_rate_hz`` or more."""
    avatars = report.get("avatars", [])
    users: set[str] = set()
    if not isinstance(avatars, list):
        return users
    for avatar in avatars:
        if not isinstance(avatar, dict):
            continue
        rate = avatar.get("rate_hz", 0.0)
        if isinstance(rate, int | float) and rate >= min_rate_hz and "user" in avatar:
            users.add(str(avatar["user"]))
    return users


def port_is_free(host: str, port: int) -> bool:
    """True when a TCP socket can bind ``host:port`` right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError:
            return False
    return True


def free_base_port(host: str, start: int, *, span: int = 3, tries: int = 50) -> int:
    """The first base port from ``start`` whose ``span`` consecutive ports are all free.

    Raises:
        RuntimeError: When none of ``tries`` candidates (stepping by ``span``) is free.
    """
    for candidate in range(start, start + span * tries, span):
        if candidate + span - 1 > 65535:
            break
        if all(port_is_free(host, candidate + k) for k in range(span)):
            return candidate
    raise RuntimeError(f"no {span} free consecutive TCP ports on {host} from {start}")


ProbeRunner = Callable[[Sequence[str], float], "dict[str, object] | None"]


def run_probe(argv: Sequence[str], timeout_s: float) -> dict[str, object] | None:
    """Run ``footfall probe --json``; its report, or None when it fails or times out."""
    try:
        result = run_captured(argv, timeout_s)
    except subprocess.TimeoutExpired:
        return None
    if result.returncode != 0:
        return None
    try:
        report = json.loads(result.stdout)
    except json.JSONDecodeError:
        return None
    return report if isinstance(report, dict) else None


def wait_for_avatars(
    options: DemoOptions,
    group: ProcessGroup,
    users: set[str],
    *,
    min_rate_hz: float = 10.0,
    probe: ProbeRunner = run_probe,
    say: Callable[[str], None] = print,
) -> dict[str, object]:
    """Probe the server until every one of ``users`` streams; the last report.

    Raises:
        ChildExited: A child exited meanwhile.
        TimeoutError: Not every user streamed within ``options.startup_timeout_s``.
    """
    deadline = time.monotonic() + options.startup_timeout_s
    seen: set[str] = set()
    while True:
        group.check_running()
        report = probe(probe_command(options), 10.0)
        if report is not None:
            now = streaming_users(report, min_rate_hz) & users
            for user in sorted(now - seen):
                say(f"  {user} is streaming")
            seen = now
            if seen == users:
                return report
        if time.monotonic() > deadline:
            missing = ", ".join(sorted(users - seen))
            raise TimeoutError(
                f"avatars not streaming after {options.startup_timeout_s:g} s: {missing} "
                f"(logs in {options.log_dir})"
            )
        time.sleep(0.5)


def tail(path: Path | None, lines: int = 15) -> str:
    """The last ``lines`` lines of a log file, indented, or '' without one."""
    if path is None or not path.exists():
        return ""
    text = path.read_text(errors="replace").splitlines()[-lines:]
    return "\n".join("    " + line for line in text)


def run_demo(
    options: DemoOptions,
    group: ProcessGroup,
    *,
    probe: ProbeRunner = run_probe,
    say: Callable[[str], None] = print,
) -> int:
    """Start everything in ``group``, run the viewer, return the exit code.

    The caller owns ``group`` and stops it (a ``with`` block), so that every
    way out of here, exceptions and signals included, stops every process.
    """
    options.log_dir.mkdir(parents=True, exist_ok=True)
    for launch in (
        server_launch(options),
        *(client_launch(options, operator) for operator in OPERATORS),
    ):
        group.start(launch.name, launch.argv, log_path=launch.log_path)
    say(f"server on {options.server}; operators:")
    for operator in OPERATORS:
        say(f"  {operator.user:<5} {operator.source:<15} {operator.motion}")
    say("waiting for three avatars ...")
    wait_for_avatars(options, group, {o.user for o in OPERATORS}, probe=probe, say=say)
    if not options.viewer:
        say("streaming; Ctrl-C stops everything" if options.seconds is None else "streaming")
        return _watch(options, group, None)
    launch = viewer_launch(options)
    group.start(launch.name, launch.argv, log_path=launch.log_path)
    if options.headless:
        say(f"rendering {options.seconds or DEFAULT_HEADLESS_SECONDS:g} s headless ...")
    else:
        say("viewer window open; close it or press Ctrl-C to stop")
    code = _watch(options, group, launch.name)
    if code != 0:
        say(f"viewer exited with status {code}; its log:\n{tail(launch.log_path)}")
        return 1
    if options.headless:
        for path in (options.video_path, options.snapshot_path):
            if not path.exists():
                say(f"viewer did not write {path}; its log:\n{tail(launch.log_path)}")
                return 1
        say(f"video:    {options.video_path.resolve()}")
        say(f"snapshot: {options.snapshot_path.resolve()}")
    say(f"logs:     {options.log_dir.resolve()}")
    return 0


def _watch(options: DemoOptions, group: ProcessGroup, until: str | None) -> int:
    """Wait for child ``until`` to end (or ``options.seconds``, or forever).

    Raises ChildExited when any other child stops first. Returns ``until``'s
    exit status, or 0 when the time ran out.
    """
    if until is None:
        deadline = None if options.seconds is None else time.monotonic() + options.seconds
    else:
        # A headless viewer stops by itself after `seconds`; allow it start-up
        # and encoding time, and stop a window after `seconds` when given.
        limit = options.seconds or DEFAULT_HEADLESS_SECONDS
        slack = 120.0 if options.headless else 10.0
        has_limit = options.headless or options.seconds is not None
        deadline = time.monotonic() + limit + slack if has_limit else None
    while True:
        if until is not None:
            code = group.wait(until, timeout_s=0.2)
            if code is not None:
                return code
        else:
            time.sleep(0.2)
        for name in group.names:
            if name != until and group.returncode(name) is not None:
                group.check_running()
        if deadline is not None and time.monotonic() > deadline:
            if until is not None and options.headless:
                raise TimeoutError(f"the headless viewer did not finish (log in {options.log_dir})")
            return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall demo``."""
    parser.description = (
        "Start a master server, three operators (ada walks a double loop, ben works "
        "standing at a bench, cleo walks with squats) and a viewer, all as footfall "
        "subprocesses. With a display the viewer opens a window; without one it renders "
        "a video and a snapshot into --out and prints where they are. Ctrl-C stops "
        "every process the demo started."
    )
    parser.add_argument(
        "--seconds",
        type=float,
        default=None,
        help=(
            "how long to run, s (headless: the video length, default "
            f"{DEFAULT_HEADLESS_SECONDS:g}; window: until it is closed)"
        ),
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help="folder for the video, the snapshot and every process's log",
    )
    parser.add_argument(
        "--headless",
        action="store_true",
        help="render to files even when a display is available",
    )
    parser.add_argument(
        "--no-viewer",
        action="store_true",
        help="run the server and the three operators only (probe them with footfall probe)",
    )
    parser.add_argument(
        "--port",
        type=int,
        default=DEFAULT_BASE_PORT,
        help="server base port (it uses PORT..PORT+2); the next free one if taken",
    )


def options_from_args(args: argparse.Namespace, environ: Mapping[str, str]) -> DemoOptions:
    """DemoOptions from parsed arguments; ValueError names a bad one."""
    headless = bool(args.headless) or not has_display(environ)
    seconds = args.seconds
    if seconds is None and headless and not args.no_viewer:
        seconds = DEFAULT_HEADLESS_SECONDS
    return DemoOptions(
        seconds=seconds,
        out_dir=Path(args.out),
        headless=headless,
        viewer=not args.no_viewer,
        base_port=int(args.port),
    )


def run(args: argparse.Namespace) -> int:
    """Run the demo; 0 on success, 1 when a part failed, 2 for bad options, 130 on Ctrl-C."""
    try:
        options = options_from_args(args, os.environ)
    except ValueError as error:
        print(f"footfall demo: {error}", file=sys.stderr)
        return 2
    try:
        port = free_base_port(options.host, options.base_port)
    except RuntimeError as error:
        print(f"footfall demo: {error}", file=sys.stderr)
        return 1
    if port != options.base_port:
        print(f"port {options.base_port} is taken; using {port}")
        options = DemoOptions(**{**options.__dict__, "base_port": port})
    try:
        with terminate_on_signals(), ProcessGroup(stop_timeout_s=5.0) as group:
            try:
                return run_demo(options, group)
            finally:
                print("stopping every demo process ...", flush=True)
    except KeyboardInterrupt:
        print("interrupted; every demo process stopped")
        return 130
    except Terminated as signalled:
        print(f"{signalled}; every demo process stopped")
        return 128 + signalled.signal_number
    except ChildExited as error:
        print(f"footfall demo: {error}; its log:\n{tail(error.log_path)}", file=sys.stderr)
        return 1
    except TimeoutError as error:
        print(f"footfall demo: {error}", file=sys.stderr)
        return 1
