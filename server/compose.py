"""A compose project of ``docker-compose.yml`` driven from the host, for benchmarks with faults.

``ComposeStack`` brings up some services of the project's compose file under a
project name and host ports of its own, and injects the faults a deployment
meets: a container restarted, a container cut off the stack's network
(``docker network disconnect``) and connected again. It also finds the
server's process on the host (``/proc``), so its memory can be read.

Needs a Docker engine and ``docker compose`` (v2) or ``docker-compose`` (v1);
``compose_command`` tells which, ``docker_problem`` why there is none.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

STEP_TIMEOUT_S = 180.0
"""Longest a single docker or compose command may take, s."""


def docker_problem() -> str | None:
    """None when a Docker engine answers, else why not (one line)."""
    if shutil.which("docker") is None:
        return "no docker command on PATH"
    try:
        result = subprocess.run(
            ["docker", "info", "--format", "{{.ServerVersion}}"],
            capture_output=True,
            text=True,
            timeout=30,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return "the Docker engine did not answer 'docker info' within 30 s"
    if result.returncode != 0:
        return f"no Docker engine answers: {(result.stderr or result.stdout).strip()}"
    return None


def compose_command() -> list[str] | None:
    """``docker compose`` (v2) when it works, else ``docker-compose`` (v1), else None."""
    for command in (["docker", "compose"], ["docker-compose"]):
        if shutil.which(command[0]) is None:
            continue
        result = subprocess.run(
            [*command, "version"], capture_output=True, text=True, timeout=30, check=False
        )
        if result.returncode == 0:
            return command
    return None


def run_checked(argv: list[str], env: dict[str, str] | None = None,
                timeout_s: float = STEP_TIMEOUT_S) -> str:  # fmt: skip
    """Run a command to completion; its stdout. RuntimeError with its output on failure."""
    result = subprocess.run(
        argv, capture_output=True, text=True, timeout=timeout_s, env=env, check=False
    )
    if result.returncode != 0:
        output = (result.stderr or result.stdout).strip()
        raise RuntimeError(f"{' '.join(argv)} exited {result.returncode}: {output}")
    return result.stdout


def remove_stale_stacks(
    command: list[str], compose_file: str, prefix: str, env: dict[str, str] | None = None
) -> None:
    """Take down compose projects named ``prefix<pid>`` whose process ``pid`` is gone.

    (A run killed before its clean-up leaves its stack behind.) ``command`` is
    the compose command (``compose_command()``), ``compose_file`` its file.
    """
    listing = run_checked(
        ["docker", "ps", "-a", "--format", '{{.Label "com.docker.compose.project"}}']
    )
    for project in sorted(set(listing.split())):
        pid = project.removeprefix(prefix)
        if project.startswith(prefix) and pid.isdigit() and not Path(f"/proc/{pid}").exists():
            stale = [*command, "-p", project, "-f", compose_file]
            subprocess.run([*stale, "down", "-v", "--remove-orphans", "-t", "1"],
                           capture_output=True, timeout=STEP_TIMEOUT_S, env=env,
                           check=False)  # fmt: skip


class ComposeStack:
    """Services of a compose file running as project ``project``.

    A context manager: ``up`` on entry, ``down -v`` on exit (always).

    Args:
        compose_file: The project's ``docker-compose.yml``.
        project: Compose project name (containers, network and volumes are prefixed with it).
        services: The services to start (their dependencies start too).
        base_port: Host port of the server's ingest; scene and control follow it
            (the file publishes them on 127.0.0.1).
        image: The Footfall image the services run (``FOOTFALL_IMAGE``).

    Raises:
        RuntimeError: No Docker engine or Compose, or a command that fails.
    """

    def __init__(self, compose_file: Path, project: str, services: list[str],
                 base_port: int, image: str) -> None:  # fmt: skip
        problem = docker_problem()
        command = compose_command()
        if problem is None and command is None:
            problem = "neither 'docker compose' nor 'docker-compose' answers 'version'"
        if problem is not None or command is None:
            raise RuntimeError(problem)
        if not compose_file.is_file():
            raise RuntimeError(f"no compose file at {compose_file}")
        self._command = command
        self._file = str(compose_file)
        self.compose = [*command, "-p", project, "-f", self._file]
        self.project = project
        self.services = services
        self.env = {
            **os.environ,
            "FOOTFALL_IMAGE": image,
            "FOOTFALL_PORT": str(base_port),
            "FOOTFALL_SCENE_PORT": str(base_port + 1),
            "FOOTFALL_CONTROL_PORT": str(base_port + 2),
        }
        self._containers: dict[str, str] = {}

    @property
    def network(self) -> str:
        """The stack's network (the file's ``footfall`` network under this project)."""
        return f"{self.project}_footfall"

    def up(self) -> None:
        """Start the services (images must be on the machine: nothing is built or pulled)."""
        try:
            run_checked([*self.compose, "up", "-d", "--no-build", *self.services], self.env, 600.0)
        except RuntimeError as error:
            self.down()
            image = self.env["FOOTFALL_IMAGE"]
            raise RuntimeError(
                f"{error}\n(the services run the image {image}: is it built? "
                "docker/build-images.sh builds footfall:local)"
            ) from None
        except BaseException:
            self.down()
            raise

    def __enter__(self) -> ComposeStack:
        self.up()
        return self

    def __exit__(self, *exc: object) -> None:
        self.down()

    def down(self) -> None:
        """Stop and remove the project's containers, network and volumes."""
        subprocess.run(
            [*self.compose, "down", "-v", "--remove-orphans", "-t", "2"],
            capture_output=True, timeout=STEP_TIMEOUT_S, env=self.env, check=False,
        )  # fmt: skip

    def remove_stale(self, prefix: str) -> None:
        """Take down projects named ``prefix<pid>`` whose process ``pid`` is gone."""
        remove_stale_stacks(self._command, self._file, prefix, self.env)

    def container(self, service: str) -> str:
        """The id of ``service``'s container."""
        if service not in self._containers:
            identifier = run_checked([*self.compose, "ps", "-a", "-q", service], self.env).strip()
            if not identifier:
                raise RuntimeError(f"no container for service {service}")
            self._containers[service] = identifier.splitlines()[0]
        return self._containers[service]

    def stop(self, service: str, grace_s: int = 5) -> None:
        """SIGTERM to the container, SIGKILL after ``grace_s``."""
        run_checked(["docker", "stop", "-t", str(grace_s), self.container(service)])

    def start(self, service: str) -> None:
        """Start the (stopped) container again."""
        run_checked(["docker", "start", self.container(service)])

    def disconnect(self, service: str) -> None:
        """Cut the container off the stack's network (no FIN, no RST: a pulled cable)."""
        run_checked(["docker", "network", "disconnect", self.network, self.container(service)])

    def connect(self, service: str) -> None:
        """Connect it again, under its service name."""
        run_checked(["docker", "network", "connect", "--alias", service, self.network,
                     self.container(service)])  # fmt: skip

    def main_pid(self, service: str) -> int | None:
        """Host pid of the container's command (the child of its init), None when stopped."""
        state = json.loads(run_checked(["docker", "inspect", self.container(service)]))[0]["State"]
        pid = int(state.get("Pid") or 0)
        if not state.get("Running") or pid <= 0:
            return None
        children = Path(f"/proc/{pid}/task/{pid}/children")
        try:
            first = children.read_text().split()
        except OSError:
            return pid
        return int(first[0]) if first else pid  # `init: true`: docker-init runs the command
