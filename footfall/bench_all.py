"""``footfall bench all``: every benchmark target in one run, with the machine it ran on.

Each target runs with its own defaults (its ``--help`` says what they are), its
tables on stderr, its figures collected from its ``--json``. The headline rows
hold each figure against its goal of SPEC §10; ``--markdown`` prints them as the
table the README quotes, ``--json OUT`` writes every figure of every target.
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import importlib
import json
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Headline:
    """One figure of a target held against its goal.

    Attributes:
        target: Benchmark target (``solver``, ``planner``, ...).
        what: What the figure is, for the table.
        key: Key of the figure in the target's JSON.
        unit: Unit printed after the value.
        goal: The goal as text (SPEC §10), or ``""``.
        met: Whether a value meets the goal, or ``None`` when there is none.
        digits: Decimals printed.
    """

    target: str
    what: str
    key: str
    unit: str = ""
    goal: str = ""
    met: Callable[[float], bool] | None = None
    digits: int = 2


HEADLINES: tuple[Headline, ...] = (
    Headline("solver", "capture problem n = 10, single call, median", "single_us_median", "µs",
             "≤ 50 µs", lambda v: v <= 50.0, 1),
    Headline("solver", "capture problem n = 10, batched 256, per problem",
             "batch256_us_per_problem", "µs", "≤ 5 µs", lambda v: v <= 5.0),
    Headline("solver", "CasADi + IPOPT reference, single call, median", "casadi_single_us_median",
             "µs", "", None, 0),
    Headline("planner", "per-tick step planning, median", "tick_ms_median", "ms", "≤ 0.5 ms",
             lambda v: v <= 0.5, 3),
    Headline("planner", "per-tick step planning, p99", "tick_ms_p99", "ms", "", None, 3),
    Headline("client", "whole client tick, median", "tick_ms_median", "ms", "≤ 1 ms",
             lambda v: v <= 1.0, 3),
    Headline("client", "… of which body IK, median", "ik_ms_median", "ms", "", None, 3),
    Headline("client", "… of which planner, median", "planner_ms_median", "ms", "", None, 3),
    Headline("network", "server fan-in 64 × 100 Hz: states lost", "lost", "", "0",
             lambda v: v == 0, 0),
    Headline("network", "server fan-in 64 × 100 Hz: end-to-end p99", "latency_ms_p99", "ms",
             "≤ 5 ms", lambda v: v <= 5.0),
    Headline("network", "server fan-in 64 × 100 Hz: server CPU", "server_cpu_fraction", "core",
             "", None),
    Headline("viewer", "viewer 1280×720, 16 avatars, mesh body, software rendering", "fps",
             "FPS", "≥ 100 FPS", lambda v: v >= 100.0, 1),
)


def machine() -> dict[str, Any]:
    """CPU model, core count, load and software of this machine, for the output's header."""
    model = platform.processor() or platform.machine()
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "python": platform.python_version(),
        "system": f"{platform.system()} {platform.release()}",
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }


def headline_rows(figures: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The headline figures found in ``figures`` (target name to its JSON), with verdicts."""
    rows = []
    for headline in HEADLINES:
        value = figures.get(headline.target, {}).get(headline.key)
        if not isinstance(value, int | float) or isinstance(value, bool):
            continue
        rows.append({
            "target": headline.target,
            "what": headline.what,
            "value": float(value),
            "unit": headline.unit,
            "goal": headline.goal,
            "met": None if headline.met is None else bool(headline.met(float(value))),
            "digits": headline.digits,
        })
    return rows


def markdown(document: Mapping[str, Any]) -> str:
    """The README's table of timings: one row a headline figure, the machine above it."""
    host = document["machine"]
    lines = [
        f"Measured {host['date']} by `footfall bench all` on {host['cpu']}, {host['cores']} "
        f"cores, load {host['load_average_1min']} at the start and "
        f"{document['load_average_1min_end']} at the end, in {document['seconds']:.0f} s.",
        "",
        "| what | measured | goal | met | command |",
        "| --- | --- | --- | --- | --- |",
    ]
    for row in document["headlines"]:
        value = f"{row['value']:.{row['digits']}f}" + (f" {row['unit']}" if row["unit"] else "")
        met = {None: "", True: "yes", False: "**no**"}[row["met"]]
        lines.append(
            f"| {row['what']} | {value} | {row['goal']} | {met} | "
            f"`footfall bench {row['target']}` |"
        )
    failed = document.get("failed", {})
    for target, reason in failed.items():
        lines.append(f"| `footfall bench {target}` | failed: {reason} | | **no** | |")
    return "\n".join(lines) + "\n"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall bench all``."""
    parser.add_argument(
        "--markdown", action="store_true",
        help="print the headline figures as a Markdown table (the README's) on stdout",
    )
    parser.add_argument(
        "--json", type=Path, metavar="OUT", help="write every figure of every target here"
    )
    parser.add_argument(
        "--only", nargs="+", metavar="TARGET", default=None,
        help="run these targets only (default: every target)",
    )


def run_target(name: str, module_name: str, extra: Sequence[str] = ()) -> dict[str, Any]:
    """Run one target with its defaults; its figures (its own output goes to stderr)."""
    module = importlib.import_module(module_name)
    parser = argparse.ArgumentParser(prog=f"footfall bench {name}")
    module.add_arguments(parser)
    with tempfile.TemporaryDirectory(prefix="footfall-bench-") as folder:
        out = Path(folder) / f"{name}.json"
        args = parser.parse_args([*extra, "--json", str(out)])
        with contextlib.redirect_stdout(sys.stderr):
            status = int(module.run(args) or 0)
        if status != 0:
            raise RuntimeError(f"exit status {status}")
        loaded: dict[str, Any] = json.loads(out.read_text())
    return loaded


def run(args: argparse.Namespace) -> int:
    """Run every target (or ``--only`` those), print the summary; 1 when a target failed."""
    from footfall.bench import TARGETS

    # the soak runs for minutes (its own command, quoted apart in the README)
    names = [name for name in TARGETS if name not in ("all", "soak")]
    if args.only:
        unknown = sorted(set(args.only) - set(names))
        if unknown:
            print(f"footfall bench all: --only: unknown target(s) {', '.join(unknown)} "
                  f"(choose from {', '.join(names)})", file=sys.stderr)
            return 2
        names = [name for name in names if name in args.only]
    host = machine()
    started = time.perf_counter()
    figures: dict[str, dict[str, Any]] = {}
    failed: dict[str, str] = {}
    for position, name in enumerate(names, 1):
        print(f"[bench all] {position}/{len(names)}: {name} ...", file=sys.stderr, flush=True)
        try:
            figures[name] = run_target(name, TARGETS[name][0])
        except Exception as error:  # one target failing must not lose the others' figures
            failed[name] = f"{type(error).__name__}: {error}"
            print(f"[bench all] {name} failed: {failed[name]}", file=sys.stderr)
    rows = headline_rows(figures)
    document: dict[str, Any] = {
        "machine": host,
        "load_average_1min_end": round(os.getloadavg()[0], 2),
        "seconds": time.perf_counter() - started,
        "headlines": rows,
        "targets": figures,
        "failed": failed,
    }
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(document, indent=2) + "\n")
    if args.markdown:
        print(markdown(document), end="")
    else:
        print(f"machine: {host['cpu']}, {host['cores']} cores, load "
              f"{host['load_average_1min']} → {document['load_average_1min_end']}")
        for row in rows:
            verdict = {None: "", True: "  (met)", False: "  (MISSED)"}[row["met"]]
            value = f"{row['value']:.{row['digits']}f} {row['unit']}".strip()
            goal = f"  goal {row['goal']}" if row["goal"] else ""
            print(f"  {row['target']:<8} {row['what']}: {value}{goal}{verdict}")
        for name, reason in failed.items():
            print(f"  {name:<8} FAILED: {reason}")
    return 1 if failed else 0
