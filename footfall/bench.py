"""``footfall bench TARGET``: timing goals are checked here, never in tests.

Each target lives in the package it measures, in a module exposing
``add_arguments(parser)`` and ``run(args) -> int`` like the subcommands.
"""

from __future__ import annotations

import argparse
import importlib

from footfall.cli import HelpFormatter

TARGETS: dict[str, tuple[str, str]] = {
    "solver": ("footfall.solver.bench", "capture-problem solves: single, batched, per backend"),
    "planner": ("footfall.client.planner_bench", "per-tick step planning on a walking sequence"),
    "client": ("footfall.client.bench", "the whole client tick, with the IK share"),
    "network": (
        "footfall.server.bench", "end-to-end latency and loss of N clients through the server"
    ),
    "relay": (
        "footfall.server.relay_bench",
        "many viewers behind relays: scenes lost, and the master's CPU against one viewer",
    ),
    "viewer": ("footfall.viewer.bench", "offscreen rendering frame rate at 1280x720"),
    "latency": (
        "footfall.latency_bench",
        "motion-to-photon: tracking sample to the viewer frame that shows it, per stage",
    ),
    "soak": (
        "footfall.server.soak",
        "many operators for minutes while clients and the server restart, a client's network "
        "is cut and a flooder runs",
    ),
    "all": ("footfall.bench_all", "every target above in one run, with the machine it ran on"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add one sub-parser per benchmark target."""
    targets = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    for name, (module_name, summary) in TARGETS.items():
        target = targets.add_parser(
            name,
            help=summary,
            description=summary[0].upper() + summary[1:] + ".",
            formatter_class=HelpFormatter,
        )
        target.set_defaults(_bench_module=module_name)
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as error:
            if error.name is not None and module_name.startswith(error.name):
                target.set_defaults(_bench_missing=True)
                continue
            raise
        module.add_arguments(target)


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark target."""
    if getattr(args, "_bench_missing", False):
        raise SystemExit(f"footfall bench {args.target}: this build has no {args._bench_module}")
    module = importlib.import_module(args._bench_module)
    return int(module.run(args) or 0)
