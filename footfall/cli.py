"""The ``footfall`` command: argument parsing that dispatches to the packages.

Each subcommand lives in the package that owns it, in a module exposing::

    def add_arguments(parser: argparse.ArgumentParser) -> None: ...
    def run(args: argparse.Namespace) -> int: ...

Modules are imported only when their subcommand runs, so ``footfall --help``
stays fast and a command never pays for the imports of another (CasADi,
OpenGL, ZeroMQ).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass

from footfall.processes import Terminated


@dataclass(frozen=True)
class Command:
    """A subcommand: the module implementing it and a one-line summary."""

    module: str
    summary: str


COMMANDS: dict[str, Command] = {
    "solve": Command("footfall.solver.cli", "solve capture problems from a JSON file"),
    "reconstruct": Command(
        "footfall.evaluation.reconstruct_cli", "reconstruct legs and body from a tracking recording"
    ),
    "eval": Command(
        "footfall.evaluation.eval_cli", "run the paper's experiments and every clip, with plots"
    ),
    "client": Command(
        "footfall.client.cli", "run one operator's avatar and publish it to a server"
    ),
    "server": Command("footfall.server.cli", "run the master server that aggregates every avatar"),
    "viewer": Command("footfall.viewer.cli", "show the scene of a server, a recording or a result"),
    "relay": Command(
        "footfall.server.relay_cli", "republish a server's scene to many viewers (chainable)"
    ),
    "vmc": Command(
        "footfall.client.vmc_cli", "send one avatar of a running scene over the VMC protocol"
    ),
    "probe": Command("footfall.server.probe_cli", "print what a running server sees"),
    "keys": Command("footfall.server.keys_cli", "make CURVE certificates for server and clients"),
    "replay": Command("footfall.server.replay_cli", "publish a scene recording again in real time"),
    "demo": Command("footfall.demo", "server, three operators and a viewer on this machine"),
    "bench": Command(
        "footfall.bench", "measure solver, planner, client, network, latency, relay or viewer speed"
    ),
}


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show an option's default only when it has one worth reading.

    ``ArgumentDefaultsHelpFormatter`` appends ``(default: None)`` to options
    without a default and ``(default: False)`` to flags; those say nothing.
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False or action.default == []:
            return action.help
        return super()._get_help_string(action)


def _load(name: str) -> object:
    command = COMMANDS[name]
    try:
        return importlib.import_module(command.module)
    except ModuleNotFoundError as error:
        if error.name is not None and command.module.startswith(error.name):
            raise SystemExit(f"footfall {name}: this build has no {command.module}") from error
        raise


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser; subcommand parsers are filled in on demand."""
    width = max(len(name) for name in COMMANDS)
    listing = "\n".join(
        f"  {name:<{width}}  {command.summary}" for name, command in COMMANDS.items()
    )
    return argparse.ArgumentParser(
        prog="footfall",
        description=(
            "Footfall gives VR avatars balanced legs from upper-body tracking "
            "(head, hands, waist) by inverting the capture problem of the "
            "inverted pendulum model."
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"commands:\n{listing}\n\n'footfall COMMAND --help' explains one command.",
        usage="footfall [-h] COMMAND [ARGS ...]",
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``footfall`` console script; returns the exit code."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not arguments or arguments[0] in ("-h", "--help"):
        parser.print_help()
        return 0 if arguments else 2
    name = arguments[0]
    if name not in COMMANDS:
        parser.print_usage(sys.stderr)
        choices = ", ".join(COMMANDS)
        print(f"footfall: unknown command {name!r} (choose from {choices})", file=sys.stderr)
        return 2
    module = _load(name)
    sub = argparse.ArgumentParser(
        prog=f"footfall {name}",
        description=COMMANDS[name].summary[0].upper() + COMMANDS[name].summary[1:] + ".",
        formatter_class=HelpFormatter,
    )
    module.add_arguments(sub)  # type: ignore[attr-defined]
    args = sub.parse_args(arguments[1:])
    try:
        return int(module.run(args) or 0)  # type: ignore[attr-defined]
    except KeyboardInterrupt:
        return 130
    except Terminated as stop:  # SIGTERM/SIGHUP turned into an exception by a command
        return 128 + stop.signal_number


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
