"""``footfall solve PROBLEMS.json --out SOLUTIONS.json [--backend NAME]``.

Reads capture problems (SPEC §2) from JSON, either a ``data/cps`` file (an
object with ``instances``, each with ``id`` and ``params``) or a plain list of
``params`` objects, solves them (one batched call per n), and writes a JSON
list, in input order, of ``{"id", "status", "phi", "lambda", "omega_i", "cost",
"boundedness_residual", "iterations"}`` (``phi`` includes φ_0; values that are
not finite, as for a problem without a linearly feasible point, are ``null``).
A plain list gets its positions as ids. One timing line goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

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
        "objects. Writes one solution per problem, in input order."
    )
    parser.add_argument("problems", type=Path, metavar="PROBLEMS.json", help="problems to solve")
    parser.add_argument(
        "--out", type=Path, required=True, metavar="SOLUTIONS.json", help="where to write"
    )
    parser.add_argument("--backend", choices=tuple(BACKENDS), default="fast", help="solver backend")


def read_problems(path: Path) -> list[tuple[Any, CaptureProblem]]:
    """(id, problem) pairs of a problem file, in file order.

    Raises:
        InputError: the file is missing, not JSON, not one of the two layouts,
            or a problem is malformed (the message names the entry and parameter).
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
    problems = []
    for index, entry in enumerate(entries):
        if layout == "instances":
            if not isinstance(entry, dict) or "params" not in entry:
                raise InputError(f"{path}: instance {index} must be an object with 'params'")
            identifier = entry.get("id", index)
            params = entry["params"]
        else:
            identifier = index
            params = entry
        try:
            problems.append((identifier, CaptureProblem.from_params(params)))
        except ValueError as error:
            raise InputError(f"{path}: problem {index} (id {identifier!r}): {error}") from None
    return problems


def _finite_list(values: np.ndarray) -> list[float | None]:
    return [float(value) if math.isfinite(value) else None for value in values.tolist()]


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


CHUNK = 256
"""Problems per batched call (progress is reported between chunks)."""


def solve_all(
    problems: Sequence[tuple[Any, CaptureProblem]],
    backend: str,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Solve every problem (batches of one n) and return the output records in input order.

    ``progress(done, total)`` is called after each batch when given.
    """
    records: list[dict[str, Any] | None] = [None] * len(problems)
    by_size: dict[int, list[int]] = {}
    for index, (_, problem) in enumerate(problems):
        by_size.setdefault(problem.n, []).append(index)
    chunks = [
        indices[start : start + CHUNK]
        for indices in by_size.values()
        for start in range(0, len(indices), CHUNK)
    ]
    done = 0
    for indices in chunks:
        group = [problems[index][1] for index in indices]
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
    """Solve the file; exit code 0, or 2 on bad input (message on stderr)."""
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
    optimal = sum(record["status"] == "optimal" for record in records)
    per_problem = elapsed / len(records) * 1e6 if records else 0.0
    print(
        f"footfall solve: {len(records)} problems ({optimal} optimal, "
        f"{len(records) - optimal} infeasible) with backend {args.backend} in "
        f"{elapsed * 1e3:.2f} ms ({per_problem:.1f} us per problem, validation and checks "
        f"included) -> {args.out}",
        file=sys.stderr,
    )
    return 0
