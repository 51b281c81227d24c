"""docker-compose.yml end to end: images, health, streaming, viewer output, failures.

Builds the images with docker/build-images.sh (the local debootstrap base and
the Footfall image, each reused when an image of the same content hash is
already on the machine), brings the whole stack up under a project name of
its own with host ports of its own, and checks through ``footfall probe``
(run on the host against the server's 127.0.0.1 ports) what a team would
see: three avatars streaming, a viewer rendering them, a killed client
removed and back, clients surviving a server restart, a client cut off the
network and back. The stack is always torn down (``down -v --remove-orphans``).

Skipped, with the reason, only where no Docker engine or no Compose answers.
"""

from __future__ import annotations

import colorsys
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import pytest

from footfall.demo import OPERATORS, free_base_port
from footfall.processes import run_captured
from footfall.server.compose import compose_command, docker_problem, remove_stale_stacks

pytestmark = pytest.mark.docker

REPO_ROOT = Path(__file__).resolve().parents[1]
COMPOSE_FILE = str(REPO_ROOT / "docker-compose.yml")
USERS = {operator.user for operator in OPERATORS}
CLIENT_RATE_HZ = 100.0
MIN_RATE_HZ = float(os.environ.get("FOOTFALL_DOCKER_MIN_RATE_HZ", "20"))
"""Floor of the rate the server measures for each 100 Hz client: a liveness
floor far below the nominal rate (two cores carry three clients, the server,
a software-rendering viewer and the healthchecks), not a performance figure
(`footfall bench network` measures that). FOOTFALL_DOCKER_MIN_RATE_HZ lowers
it on a machine that other work keeps busy."""
BUILD_TIMEOUT_S = 1200.0
STEP_TIMEOUT_S = 90.0

T = TypeVar("T")


def run(argv: list[str], timeout_s: float = 120.0, env: dict[str, str] | None = None) -> str:
    """Run a command to completion; its stdout; AssertionError with its output on failure."""
    result = subprocess.run(
        argv, capture_output=True, text=True, timeout=timeout_s, env=env, cwd=REPO_ROOT
    )
    if result.returncode != 0:
        raise AssertionError(
            f"{' '.join(argv)} exited {result.returncode}:\n{result.stdout}\n{result.stderr}"
        )
    return result.stdout


def wait_until(what: str, check: Callable[[], T | None], timeout_s: float = STEP_TIMEOUT_S) -> T:
    """Call ``check`` every 0.5 s until it returns a value other than None/False."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = check()
        if value is not None and value is not False:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {what}")
        time.sleep(0.5)


@dataclass
class Stack:
    """A running compose project and how to talk to it."""

    compose: list[str]
    project: str
    env: dict[str, str]
    base_port: int
    image: str
    last_probe: dict[str, Any] | None = None
    accepted: dict[tuple[str, str], int] = field(default_factory=dict)

    def compose_run(self, *arguments: str, timeout_s: float = 180.0) -> str:
        return run(
            [*self.compose, "-p", self.project, "-f", "docker-compose.yml", *arguments],
            timeout_s=timeout_s,
            env=self.env,
        )

    def container(self, service: str) -> str:
        identifier = self.compose_run("ps", "-a", "-q", service).strip()
        if not identifier:
            raise AssertionError(f"no container for service {service}")
        return identifier

    def inspect(self, service: str) -> dict[str, Any]:
        data = json.loads(run(["docker", "inspect", self.container(service)]))
        return dict(data[0])

    def health(self, service: str) -> str:
        state = self.inspect(service)["State"]
        return str(state.get("Health", {}).get("Status", "none"))

    @property
    def network(self) -> str:
        return f"{self.project}_footfall"

    def probe(self) -> dict[str, Any] | None:
        """``footfall probe --json`` from the host; None when the server does not answer."""
        argv = [
            sys.executable, "-m", "footfall.cli", "probe",
            "--server", f"127.0.0.1:{self.base_port}", "--seconds", "0", "--json",
        ]  # fmt: skip
        try:
            result = run_captured(argv, timeout_s=20.0)
        except subprocess.TimeoutExpired:
            return None
        if result.returncode != 0:
            return None
        self.last_probe = json.loads(result.stdout)
        return self.last_probe

    def rates(self) -> dict[str, float]:
        """Rate (Hz) of every avatar the server sees; empty when it does not answer."""
        report = self.probe()
        if report is None:
            return {}
        return {str(a["user"]): float(a["rate_hz"]) for a in report["avatars"]}

    def streaming(self) -> set[str]:
        """Users whose accepted-state count grew since the previous call, and fresh.

        Compares two probes, so it does not depend on the machine's speed.
        """
        report = self.probe()
        if report is None:
            self.accepted = {}
            return set()
        now = {
            (str(a["user"]), str(a["session_id"])): int(a["accepted"])
            for a in report["avatars"]
            if a["has_skeleton"] and float(a["age_s"]) < float(report["timeout_s"])
        }
        grew = {key[0] for key, count in now.items() if count > self.accepted.get(key, count)}
        self.accepted = now
        return grew

    def wait_streaming(self, users: set[str], what: str) -> set[str]:
        def check() -> set[str] | None:
            seen = self.streaming()
            return seen if seen >= users else None

        self.accepted = {}
        try:
            return wait_until(what, check)
        except AssertionError as error:
            raise AssertionError(f"{error}; last probe: {self.last_probe}") from None

    def wait_absent(self, user: str, what: str) -> None:
        def check() -> bool:
            report = self.probe()
            return report is not None and user not in {a["user"] for a in report["avatars"]}

        wait_until(what, check)

    def logs(self) -> str:
        try:
            return self.compose_run("logs", "--no-color", "--tail", "30", timeout_s=60.0)
        except (AssertionError, subprocess.TimeoutExpired) as error:
            return f"(no logs: {error})"


@pytest.fixture(scope="module")
def compose() -> list[str]:
    reason = docker_problem()
    if reason is not None:
        pytest.skip(reason)
    command = compose_command()
    if command is None:
        pytest.skip("neither 'docker compose' nor 'docker-compose' answers 'version'")
    return command


@pytest.fixture(scope="module")
def image(compose: list[str]) -> str:
    """footfall:<content hash>, built unless already on the machine."""
    started = time.monotonic()
    tag = run([str(REPO_ROOT / "docker" / "build-images.sh")], timeout_s=BUILD_TIMEOUT_S).strip()
    print(f"image {tag} ready in {time.monotonic() - started:.0f} s", file=sys.stderr)
    return tag


@pytest.fixture(scope="module")
def stack(compose: list[str], image: str) -> Iterator[Stack]:
    remove_stale_stacks(compose, COMPOSE_FILE, "footfalltest")
    base_port = free_base_port("127.0.0.1", 15570)
    project = f"footfalltest{os.getpid()}"
    env = {
        **os.environ,
        "FOOTFALL_IMAGE": image,
        "FOOTFALL_PORT": str(base_port),
        "FOOTFALL_SCENE_PORT": str(base_port + 1),
        "FOOTFALL_CONTROL_PORT": str(base_port + 2),
    }
    running = Stack(compose, project, env, base_port, image)
    try:
        started = time.monotonic()
        running.compose_run("up", "-d", "--no-build")
        print(f"stack up in {time.monotonic() - started:.0f} s", file=sys.stderr)
        yield running
    except BaseException:
        print(running.logs(), file=sys.stderr)
        raise
    finally:
        running.compose_run("down", "-v", "--remove-orphans", "-t", "5", timeout_s=180.0)


@pytest.fixture()
def all_streaming(stack: Stack, request: pytest.FixtureRequest) -> Iterator[Stack]:
    """The stack with all three avatars streaming; its logs printed when a test fails."""
    stack.wait_streaming(USERS, "all three avatars to stream")
    yield stack


def test_curve_override_admits_the_keyed_client_and_refuses_a_keyless_probe(
    compose: list[str], image: str, tmp_path: Path
) -> None:
    """docker-compose.curve.yml: keys made by `footfall keys`, CURVE on end to end.

    Runs first, on a small stack of its own (keys, server, one client), before
    the main stack is up.
    """
    remove_stale_stacks(compose, COMPOSE_FILE, "footfalltest")
    base_port = free_base_port("127.0.0.1", 15670)
    env = {
        **os.environ,
        "FOOTFALL_IMAGE": image,
        "FOOTFALL_PORT": str(base_port),
        "FOOTFALL_SCENE_PORT": str(base_port + 1),
        "FOOTFALL_CONTROL_PORT": str(base_port + 2),
    }
    project = f"footfalltest{os.getpid()}curve"
    files = ["-f", "docker-compose.yml", "-f", "docker-compose.curve.yml"]
    curve = [*compose, "-p", project, *files]
    keys = tmp_path / "keys"
    keys.mkdir()
    try:
        run([*curve, "up", "-d", "--no-build", "server", "client-ada"], 300.0, env)
        server = run([*curve, "ps", "-a", "-q", "server"], 60.0, env).strip()
        for name in ("server.key", "viewer.key", "viewer.key_secret"):  # a viewer's pair
            run(["docker", "cp", f"{server}:/keys/{name}", str(keys / name)])
        address = f"127.0.0.1:{base_port}"

        def probe(*extra: str) -> dict[str, Any] | None:
            argv = [sys.executable, "-m", "footfall.cli", "probe", "--server", address,
                    "--seconds", "0", "--timeout", "2", "--json", *extra]  # fmt: skip
            result = run_captured(argv, timeout_s=30.0)
            return json.loads(result.stdout) if result.returncode == 0 else None

        def ada_streams() -> dict[str, Any] | None:
            report = probe("--curve", str(keys))
            users = [a["user"] for a in report["avatars"]] if report else []
            return report if "ada" in users else None

        report = wait_until("ada to stream through CURVE", ada_streams)
        assert report["curve"] is True
        assert probe() is None, "a probe without the server's key got an answer"
        (keys / "viewer.key_secret").unlink()  # the server's key alone: not an allowed viewer
        run(["docker", "cp", f"{server}:/keys/ada.key_secret", str(keys / "ada.key_secret")])
        assert probe("--curve", str(keys), "--key", "ada") is None, "an operator's key watched"
    finally:
        run([*curve, "down", "-v", "--remove-orphans", "-t", "2"], 180.0, env)


def test_a_soak_in_the_compose_stack_cuts_a_real_clients_network_and_loses_nothing(
    compose: list[str], image: str, tmp_path: Path
) -> None:
    """`footfall bench soak --compose`: the issue's minute in CI, on a stack of its own.

    The server and the three real clients in containers, the cut a `docker network
    disconnect`, the server's restarts its container's; generators make up 32 operators,
    not the README soak's 64, which two cores in CI right after the image build do not
    keep up with (docs/experiments.md). Runs before the main stack is up, for the same
    reason.
    """
    remove_stale_stacks(compose, COMPOSE_FILE, "footfalltest")
    out = tmp_path / "soak.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "soak", "--minutes", "1",
         "--clients", "32", "--compose", COMPOSE_FILE,
         "--image", image, "--json", str(out)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    print(json.dumps({key: data[key] for key in ("faults", "states_lost_outside_outages",
                      "real_clients", "server_lifetimes", "load_average_1min")}),
          file=sys.stderr)  # fmt: skip
    assert data["stack"] == "compose"
    assert data["network_cut"].startswith("docker network disconnect of client-cleo")
    cut = [fault for fault in data["faults"] if fault["kind"] == "network cut"]
    assert len(cut) == 1 and cut[0]["avatars"] == 1
    # back after a heartbeat timeout and a reconnect every 0.1-1 s, with room for a
    # loaded CI machine (docs/experiments.md); the resolver's bound is tested below
    assert cut[0]["back_after_s"] is not None and cut[0]["back_after_s"] <= 5.0
    real = data["real_clients"]
    assert real["users"] == sorted(USERS)
    assert real["states_outside_outages"] > 3 * MIN_RATE_HZ * 30  # counted over most of it
    assert data["states_lost_outside_outages"] == 0
    assert all(fault["back_after_s"] is not None for fault in data["faults"])
    assert len(data["server_lifetimes"]) == 3
    assert all(life["rss_mb_start"] > 0 and life["rss_mb_end"] > 0
               for life in data["server_lifetimes"])  # fmt: skip
    project = data["compose_project"]
    assert project.startswith("footfallsoak")
    leftover = run(["docker", "ps", "-a", "-q", "--filter",
                    f"label=com.docker.compose.project={project}"])  # fmt: skip
    assert leftover.strip() == ""  # the soak took its stack down



def test_a_compose_soak_without_its_image_says_so_and_leaves_nothing(
    compose: list[str], tmp_path: Path
) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "soak", "--minutes", "1",
         "--compose", COMPOSE_FILE, "--image",
         "footfall:no-such-image"],
        capture_output=True, text=True, timeout=300, cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 1, result.stderr
    assert "footfall:no-such-image: is it built? docker/build-images.sh" in result.stderr
    projects = run(["docker", "ps", "-a", "--format", '{{.Label "com.docker.compose.project"}}'])
    networks = run(["docker", "network", "ls", "--format", "{{.Name}}"])
    assert not [name for name in projects.split() + networks.split()
                if name.startswith("footfallsoak")]  # fmt: skip

def test_stack_gets_healthy_and_three_avatars_stream_at_their_rate(all_streaming: Stack) -> None:
    stack = all_streaming
    wait_until("the server to be healthy", lambda: stack.health("server") == "healthy")
    rates = stack.rates()
    print(f"rates measured by the server, Hz: {rates}", file=sys.stderr)
    assert set(rates) == USERS
    for user, rate in rates.items():
        assert rate >= MIN_RATE_HZ, f"{user} streams at {rate} Hz (nominal {CLIENT_RATE_HZ:g})"
    report = stack.last_probe
    assert report is not None and report["rejected"] == {}
    for operator in OPERATORS:
        service = f"client-{operator.user}"
        wait_until(f"{service} to be healthy", partial(is_healthy, stack, service))


def is_healthy(stack: Stack, service: str) -> bool:
    return stack.health(service) == "healthy"


def user_colours_of_the_live_scene(stack: Stack) -> dict[str, tuple[float, float, float]]:
    """The colour the viewer gives each user, from the live scene's skeletons."""
    from footfall.server.subscriber import SceneSubscriber
    from footfall.viewer.geometry import user_colours

    with SceneSubscriber(f"127.0.0.1:{stack.base_port}") as subscriber:

        def complete() -> Any:
            scene = subscriber.poll(0.5)
            if scene is not None and set(scene.avatars) == USERS and set(scene.skeletons) >= USERS:
                return scene
            return None

        scene = wait_until("a full scene with three skeletons", complete, timeout_s=30.0)
    return user_colours(scene)


def colour_pixel_counts(
    image: np.ndarray, colours: dict[str, tuple[float, float, float]]
) -> dict[str, int]:
    """Pixels of ``image`` (H, W, 3 uint8) whose hue is that of each user's colour.

    Only strongly saturated pixels count (shaded avatar segments), so the HUD's
    pale name labels in the same hues do not.
    """
    rgb = image.reshape(-1, 3).astype(float) / 255.0
    high = rgb.max(axis=1)
    low = rgb.min(axis=1)
    saturation = np.where(high > 0, (high - low) / np.maximum(high, 1e-9), 0.0)
    strong = (saturation > 0.6) & (high > 0.25)
    pixels = rgb[strong]
    hues = np.array([colorsys.rgb_to_hsv(*p)[0] for p in pixels]) if len(pixels) else np.zeros(0)
    counts = {}
    for user, colour in colours.items():
        hue = colorsys.rgb_to_hsv(*colour)[0]
        distance = np.abs((hues - hue + 0.5) % 1.0 - 0.5)
        counts[user] = int(np.count_nonzero(distance < 0.03))
    return counts


@pytest.mark.parametrize(
    ("service", "snapshot"), [("viewer", "scene.png"), ("viewer-relayed", "relayed.png")]
)
def test_viewer_output_shows_the_three_avatars(
    all_streaming: Stack, tmp_path: Path, service: str, snapshot: str
) -> None:
    """The viewer on the master, and the one behind the relay, both draw every operator."""
    from PIL import Image

    stack = all_streaming
    colours = user_colours_of_the_live_scene(stack)
    assert set(colours) == USERS
    copied = tmp_path / snapshot
    last_counts: dict[str, int] = {}

    def three_colours() -> bool:
        nonlocal last_counts
        copied.unlink(missing_ok=True)
        result = subprocess.run(
            ["docker", "cp", f"{stack.container(service)}:/out/{snapshot}", str(copied)],
            capture_output=True,
            timeout=60,
        )
        if result.returncode != 0 or not copied.exists():
            return False
        try:
            image = np.asarray(Image.open(copied).convert("RGB"))
        except OSError:  # caught while being written
            return False
        last_counts = colour_pixel_counts(image, colours)
        return all(count >= 50 for count in last_counts.values())

    try:
        wait_until(f"a {service} snapshot showing all three user colours", three_colours, 120.0)
    except AssertionError as error:
        raise AssertionError(f"{error}; pixels per user colour: {last_counts}") from None


def test_killed_client_is_removed_and_comes_back(all_streaming: Stack) -> None:
    stack = all_streaming
    run(["docker", "kill", stack.container("client-ben")])
    stack.wait_absent("ben", "the killed client's avatar to be removed")
    stack.wait_streaming(USERS - {"ben"}, "the other two to keep streaming")
    stack.compose_run("start", "client-ben")
    stack.wait_streaming(USERS, "ben to come back after a restart")


def test_crashed_client_is_restarted_by_its_restart_policy(all_streaming: Stack) -> None:
    stack = all_streaming
    container = stack.container("client-ada")
    restarts = int(stack.inspect("client-ada")["RestartCount"])
    # Kill every process of the container but its PID 1 (docker-init), as a
    # crash would: the client dies, docker-init exits, the policy restarts it.
    subprocess.run(["docker", "exec", container, "sh", "-c", "kill -9 -1"], timeout=60, check=False)
    wait_until(
        "the restart policy to restart ada",
        lambda: int(stack.inspect("client-ada")["RestartCount"]) > restarts,
    )
    stack.wait_streaming(USERS, "ada to stream again after the restart")


def test_clients_survive_a_server_restart_and_reappear(all_streaming: Stack) -> None:
    stack = all_streaming
    clients = [f"client-{operator.user}" for operator in OPERATORS]
    before = {service: stack.inspect(service)["State"]["StartedAt"] for service in clients}
    stack.compose_run("stop", "-t", "5", "server")
    wait_until("the server to stop answering", lambda: stack.probe() is None, timeout_s=30.0)
    time.sleep(2.0)  # the clients keep ticking with nobody to publish to
    for service in clients:
        state = stack.inspect(service)["State"]
        assert state["Running"], f"{service} stopped with the server: {state}"
    stack.compose_run("start", "server")
    stack.wait_streaming(USERS, "every avatar to reappear when the server returns")
    after = {service: stack.inspect(service)["State"]["StartedAt"] for service in clients}
    assert after == before, "a client container was restarted instead of reconnecting"


def test_a_name_lookup_in_a_container_cut_off_the_network_gives_up_within_a_second(
    all_streaming: Stack,
) -> None:
    """The resolver's timeout bounds how long a cut client's reconnect can stall."""
    stack = all_streaming
    container = stack.container("client-cleo")
    lookup = ("import socket, time\nt = time.monotonic()\ntry:\n"
              "    socket.getaddrinfo('server', 5570)\nexcept OSError:\n    pass\n"
              "print(time.monotonic() - t)")  # fmt: skip
    run(["docker", "network", "disconnect", stack.network, container])
    try:
        took = float(run(["docker", "exec", container, "python3", "-c", lookup], 60.0))
    finally:
        run(["docker", "network", "connect", "--alias", "client-cleo", stack.network, container])
    assert took < 2.0, f"a lookup without a network took {took:.1f} s"
    stack.wait_streaming(USERS, "cleo to come back after the network returns")


def test_client_cut_off_the_network_and_back(all_streaming: Stack) -> None:
    stack = all_streaming
    container = stack.container("client-cleo")
    run(["docker", "network", "disconnect", stack.network, container])
    try:
        stack.wait_absent("cleo", "the disconnected client's avatar to be removed")
        stack.wait_streaming(USERS - {"cleo"}, "the other two to keep streaming")
        assert stack.inspect("client-cleo")["State"]["Running"]
    finally:
        run(["docker", "network", "connect", "--alias", "client-cleo", stack.network, container])
    stack.wait_streaming(USERS, "cleo to come back after the network returns")


# --- docker/build-images.sh against a stand-in `docker` (no engine needed) --------------

STAND_IN_DOCKER = """#!/bin/sh
echo "$*" >> "$DOCKER_CALLS"
case "$1 $2" in
  "image inspect") echo sha256:stand-in; exit 0 ;;
  "image ls") cat "$DOCKER_TAGS"; exit 0 ;;
esac
case "$1" in
  tag|rmi) exit 0 ;;
esac
echo "unexpected: docker $*" >&2
exit 1
"""


def run_build_images_with_stand_in(tmp_path: Path, tags: list[str]) -> tuple[str, list[str]]:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir(parents=True)
    docker = bin_dir / "docker"
    docker.write_text(STAND_IN_DOCKER)
    docker.chmod(0o755)
    (tmp_path / "tags").write_text("".join(f"{tag}\n" for tag in tags))
    env = {
        **os.environ,
        "PATH": f"{bin_dir}:{os.environ['PATH']}",
        "BASE_IMAGE": "footfall-base:stand-in",
        "DOCKER_CALLS": str(tmp_path / "calls"),
        "DOCKER_TAGS": str(tmp_path / "tags"),
    }
    tag = run([str(REPO_ROOT / "docker" / "build-images.sh")], 60.0, env).strip()
    return tag, (tmp_path / "calls").read_text().splitlines()


def test_build_images_reuses_an_image_of_the_same_content_on_a_machine_with_no_other(tmp_path):
    # The first version failed here (exit 1 under pipefail: grep matched no old tag).
    tag, calls = run_build_images_with_stand_in(tmp_path, tags=[])
    assert tag.startswith("footfall:") and len(tag) == len("footfall:") + 12
    assert f"image inspect {tag}" in calls
    assert f"tag {tag} footfall:local" in calls
    assert not any(call.startswith("build") for call in calls)


def test_build_images_keeps_the_newest_content_tags(tmp_path):
    first, _ = run_build_images_with_stand_in(tmp_path / "first", tags=[])
    current = first.removeprefix("footfall:")
    older = ["aaaaaaaaaaa1", "aaaaaaaaaaa2", "aaaaaaaaaaa3", "aaaaaaaaaaa4"]
    tag, calls = run_build_images_with_stand_in(
        tmp_path / "second", tags=[current, "local", *older]
    )
    assert tag == first
    assert [call for call in calls if call.startswith("rmi")] == [
        "rmi footfall:aaaaaaaaaaa3",
        "rmi footfall:aaaaaaaaaaa4",
    ]

