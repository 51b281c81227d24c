"""``footfall solve PROBLEMS.json --out SOLUTIONS.json [--backend NAME]``.

Reads capture problems (SPEC §2) from JSON, either a ``data/cps`` file (an
object with ``instances``, each with ``id`` and ``params``) or a plain list of
``params`` objects, solves them (one batched call per n), and writes a JSON
list, in input order, of ``{"id", "status", "phi", "lambda", "omega_i", "cost",
"boundedness_residual", "iterations"}`` (``phi`` includes φ_0; values that are
not finite, as for a problem without a linearly feasible point, are ``null``).
A plain list gets its positions as ids. One timing line goes to stderr.

A malformed problem does not stop the others: it gets the status ``invalid``
and its ``reason``, the valid ones are solved, and the exit code is 1 (0 when
every problem was valid, 2 only for a file that cannot be read as problems).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, cast

import numpy as np

from footfall.solver.backends import BACKENDS, get_backend
from footfall.solver.capture_problem import SCALAR_PARAMETERS, CaptureProblem, solve_batch


class InputError(Exception):
    """A problem file that cannot be read; the message says where and why."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``footfall solve``."""
    parser.description = (
        "Solve capture problems (SPEC section 2) read from a JSON file: a data/cps file "
        "(an object with 'instances', each with 'id' and 'params') or a plain list of params "
        "objects. Writes one solution per problem, in input order. A malformed problem gets "
        "the status 'invalid' and its reason, the others are solved; exit 0 when every "
        "problem was valid, 1 when some were invalid, 2 when the file cannot be read."
    )
    parser.add_argument("problems", type=Path, metavar="PROBLEMS.json", help="problems to solve")
    parser.add_argument(
        "--out", type=Path, required=True, metavar="SOLUTIONS.json", help="where to write"
    )
    parser.add_argument("--backend", choices=tuple(BACKENDS), default="fast", help="solver backend")


Entry = tuple[Any, CaptureProblem | str]
"""A problem of a file: its id and the problem, or why it is not one."""


def read_problems(path: Path) -> list[Entry]:
    """(id, problem or reason) pairs of a problem file, in file order.

    A malformed entry is kept with the reason it is not a problem (the
    parameter and what is wrong), so that the others can still be solved.

    Raises:
        InputError: the file is missing, not JSON, or not one of the two layouts.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise InputError(f"cannot read {path}: {error.strerror or error}") from None
    try:
        document = json.loads(text)
    except json.JSONDecodeError as error:
        raise InputError(f"{path} is not valid JSON: {error}") from None
    if isinstance(document, dict):
        if "instances" not in document:
            raise InputError(
                f"{path}: expected an object with 'instances' or a list of params objects, "
                f"got an object with keys {sorted(document)[:8]}"
            )
        entries = document["instances"]
        if not isinstance(entries, list):
            raise InputError(f"{path}: 'instances' must be a list, got {type(entries).__name__}")
        layout = "instances"
    elif isinstance(document, list):
        entries = document
        layout = "list"
    else:
        raise InputError(
            f"{path}: expected an object with 'instances' or a list of params objects, "
            f"got {type(document).__name__}"
        )
    problems: list[Entry] = []
    for index, entry in enumerate(entries):
        if layout == "instances":
            identifier = entry.get("id", index) if isinstance(entry, dict) else index
            if not isinstance(entry, dict) or "params" not in entry:
                problems.append((identifier, f"instance {index} must be an object with 'params'"))
                continue
            params = entry["params"]
        else:
            identifier = index
            params = entry
        try:
            problems.append((identifier, CaptureProblem.from_params(params)))
        except (TypeError, ValueError) as error:
            problems.append((identifier, f"problem {index} (id {identifier!r}): {error}"))
    return problems


def _finite_list(values: np.ndarray) -> list[float | None]:
    return [float(value) if math.isfinite(value) else None for value in values.tolist()]


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


MAX_REASONS_SHOWN = 10
"""Invalid problems whose reason is also printed on stderr (all are in the output)."""
CHUNK = 256
"""Problems per batched call (progress is reported between chunks)."""


def solve_all(
    problems: Sequence[Entry],
    backend: str,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Solve every valid problem (batches of one n); the output records in input order.

    An entry that is a reason, not a problem, gets the status ``invalid`` and
    that ``reason``. ``progress(done, total)`` is called after each batch when given.
    """
    records: list[dict[str, Any] | None] = [None] * len(problems)
    by_size: dict[int, list[int]] = {}
    for index, (identifier, problem) in enumerate(problems):
        if isinstance(problem, str):
            records[index] = {
                "id": identifier, "status": "invalid", "reason": problem, "phi": None,
                "lambda": None, "omega_i": None, "cost": None, "boundedness_residual": None,
                "iterations": 0,
            }  # fmt: skip
            continue
        by_size.setdefault(problem.n, []).append(index)
    chunks = [
        indices[start : start + CHUNK]
        for indices in by_size.values()
        for start in range(0, len(indices), CHUNK)
    ]
    done = len(problems) - sum(len(indices) for indices in by_size.values())
    for indices in chunks:
        group = [cast(CaptureProblem, problems[index][1]) for index in indices]
        batch = solve_batch(
            np.array([problem.delta for problem in group]),
            backend=backend,
            **{name: np.array([getattr(p, name) for p in group]) for name in SCALAR_PARAMETERS},
        )
        for position, index in enumerate(indices):
            solution = batch.item(position)
            records[index] = {
                "id": problems[index][0],
                "status": solution.status,
                "phi": _finite_list(solution.phi),
                "lambda": _finite_list(solution.lambda_),
                "omega_i": _finite(solution.omega_i),
                "cost": _finite(solution.cost),
                "boundedness_residual": _finite(solution.boundedness_residual),
                "iterations": solution.iterations,
            }
        done += len(indices)
        if progress is not None:
            progress(done, len(problems))
    return [record for record in records if record is not None]


def run(args: argparse.Namespace) -> int:
    """Solve the file; exit 0, 1 when some problems were invalid, 2 on an unreadable file."""
    try:
        problems = read_problems(args.problems)
    except InputError as error:
        print(f"footfall solve: {error}", file=sys.stderr)
        return 2
    get_backend(args.backend)  # import outside the timing
    start = time.perf_counter()
    last = [start]

    def progress(done: int, total: int) -> None:
        now = time.perf_counter()
        if now - last[0] >= 1.0 and done < total:
            last[0] = now
            print(f"footfall solve: {done}/{total} solved ...", file=sys.stderr, flush=True)

    records = solve_all(problems, args.backend, progress)
    elapsed = time.perf_counter() - start
    try:
        args.out.write_text(json.dumps(records, indent=1, allow_nan=False) + "\n", encoding="utf-8")
    except OSError as error:
        reason = error.strerror or error
        print(f"footfall solve: cannot write {args.out}: {reason}", file=sys.stderr)
        return 2
    invalid = [record for record in records if record["status"] == "invalid"]
    for record in invalid[:MAX_REASONS_SHOWN]:
        print(f"footfall solve: invalid: {record['reason']}", file=sys.stderr)
    if len(invalid) > MAX_REASONS_SHOWN:
        print(
            f"footfall solve: ... and {len(invalid) - MAX_REASONS_SHOWN} more invalid "
            f"(their reasons are in {args.out})",
            file=sys.stderr,
        )
    optimal = sum(record["status"] == "optimal" for record in records)
    solved = len(records) - len(invalid)
    per_problem = elapsed / solved * 1e6 if solved else 0.0
    print(
        f"footfall solve: {len(records)} problems ({optimal} optimal, "
        f"{solved - optimal} infeasible, {len(invalid)} invalid) with backend {args.backend} in "
        f"{elapsed * 1e3:.2f} ms ({per_problem:.1f} us per problem, validation and checks "
        f"included) -> {args.out}",
        file=sys.stderr,
    )
    return 1 if invalid else 0
