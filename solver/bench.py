"""``footfall bench solver [--json OUT]``: capture-problem solve times.

Measures, on the shared reference instances (``../shared/data/cps``, or
``--data DIR``; generated feasible instances when neither exists):

- single-call median and p99 in µs of ``solve(problem)`` per backend, n = 10;
- batched µs per problem of ``BatchSolver.solve`` (fast backend) for batches
  of 1, 16, 64 and 256 problems, n = 10;
- iterations of the fast backend;
- ``n20_over_n10``: batched (256) µs per problem at n = 20 over n = 10, on
  the same physical problems resampled on uniform s-grids of both sizes.

Timings are wall-clock (``time.perf_counter``) in this process, validation and
the constraint check included, with the garbage collector on: on a shared
machine they are noisy, so run it more than once.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from footfall.solver.backends import BACKENDS, fast, get_backend
from footfall.solver.capture_problem import SCALAR_PARAMETERS, BatchSolver, CaptureProblem, solve

BATCH_SIZES: tuple[int, ...] = (1, 16, 64, 256)


def default_data_dir() -> Path:
    """``$FOOTFALL_SHARED_DATA/cps`` or ``../shared/data/cps`` beside the checkout."""
    override = os.environ.get("FOOTFALL_SHARED_DATA")
    root = Path(override) if override else Path(__file__).resolve().parents[2] / "shared" / "data"
    return root / "cps"


def uniform_delta(n: int) -> np.ndarray:
    """δ_j = s_(j+1)² − s_j² on the uniform grid s_j = j / n."""
    s = np.linspace(0.0, 1.0, n + 1)
    return np.diff(s * s)


def generated_problems(count: int, n: int = 10, seed: int = 0) -> list[CaptureProblem]:
    """Feasible capture problems by construction (a witness satisfies every constraint).

    A smooth random walk of λ inside [λ_min, λ_max] starting at g/z̄_f gives a
    witness φ; ż_i is chosen so that b(φ) = 0, and the ω_i interval contains
    √φ_n. The witness is feasible, not the optimum.
    """
    rng = np.random.default_rng(seed)
    g = 9.80665
    problems: list[CaptureProblem] = []
    delta = uniform_delta(n)
    while len(problems) < count:
        z_f = rng.uniform(0.7, 1.1)
        z_bar = rng.uniform(0.7, 1.1)
        lambda_min, lambda_max = 0.1 * g, 2.0 * g
        lambda_ = np.empty(n)
        lambda_[0] = g / z_f
        slope = rng.normal(0.0, 1.0)
        for j in range(1, n):
            slope += rng.normal(0.0, 0.5)
            lambda_[j] = np.clip(lambda_[j - 1] + slope * 10.0 / n, lambda_min, lambda_max)
        phi = np.concatenate([[0.0], np.cumsum(lambda_ * delta)])
        root = np.sqrt(phi)
        zd_bar = g * float(np.sum(delta / (root[1:] + root[:-1]))) - root[-1] * z_bar
        if abs(zd_bar) > 1.5:
            continue
        omega = float(root[-1])
        problems.append(
            CaptureProblem(
                g=g,
                lambda_min=lambda_min,
                lambda_max=lambda_max,
                omega_i_min=omega * rng.uniform(0.6, 0.99),
                omega_i_max=omega * rng.uniform(1.01, 1.4),
                z_bar=z_bar,
                zd_bar=zd_bar,
                z_f=z_f,
                delta=delta,
            )
        )
    return problems


def resampled(problem: CaptureProblem, n: int) -> CaptureProblem:
    """The same parameters on the uniform grid with n intervals."""
    return CaptureProblem(**problem.parameters(), delta=uniform_delta(n))


def load_instances(directory: Path) -> list[CaptureProblem]:
    """Every instance of every ``*.json`` file of a ``data/cps`` folder (none if absent)."""
    problems: list[CaptureProblem] = []
    if not directory.is_dir():
        return problems
    for path in sorted(directory.glob("*.json")):
        document = json.loads(path.read_text(encoding="utf-8"))
        for instance in document.get("instances", []):
            problems.append(CaptureProblem.from_params(instance["params"]))
    return problems


def _batch_arguments(problems: Sequence[CaptureProblem]) -> tuple[np.ndarray, dict[str, Any]]:
    delta = np.array([problem.delta for problem in problems])
    parameters = {
        name: np.array([getattr(problem, name) for problem in problems])
        for name in SCALAR_PARAMETERS
    }
    return delta, parameters


def _time_calls(call: Callable[[], object], repeats: int) -> np.ndarray:
    times = np.empty(repeats)
    for index in range(repeats):
        start = time.perf_counter()
        call()
        times[index] = time.perf_counter() - start
    return times


def single_call(problems: Sequence[CaptureProblem], backend: str, repeats: int) -> dict[str, float]:
    """Median and p99 µs of one ``solve`` call, pooled over problems and repeats."""
    for problem in problems:
        solve(problem, backend=backend)
    times = []
    for _ in range(repeats):
        for problem in problems:
            start = time.perf_counter()
            solve(problem, backend=backend)
            times.append(time.perf_counter() - start)
    pooled = np.array(times) * 1e6
    return {"median": float(np.median(pooled)), "p99": float(np.percentile(pooled, 99))}


def batched(problems: Sequence[CaptureProblem], size: int, repeats: int) -> float:
    """Median µs per problem of ``BatchSolver.solve`` on ``size`` problems (cycled)."""
    chosen = [problems[index % len(problems)] for index in range(size)]
    delta, parameters = _batch_arguments(chosen)
    solver = BatchSolver(delta)
    solver.solve(**parameters)
    times = _time_calls(lambda: solver.solve(**parameters), repeats)
    return float(np.median(times)) * 1e6 / size


def interleaved_ratio(
    first: Sequence[CaptureProblem], second: Sequence[CaptureProblem], size: int, repeats: int
) -> tuple[float, float]:
    """Median µs per problem of two batches timed alternately (both see the same load)."""
    solvers = []
    for problems in (first, second):
        chosen = [problems[index % len(problems)] for index in range(size)]
        delta, parameters = _batch_arguments(chosen)
        solver = BatchSolver(delta)
        solver.solve(**parameters)
        solvers.append((solver, parameters))
    times = np.empty((repeats, 2))
    for index in range(repeats):
        for which, (solver, parameters) in enumerate(solvers):
            start = time.perf_counter()
            solver.solve(**parameters)
            times[index, which] = time.perf_counter() - start
    medians = np.median(times, axis=0) * 1e6 / size
    return float(medians[0]), float(medians[1])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``footfall bench solver``."""
    parser.add_argument("--json", type=Path, metavar="OUT", help="write the figures as JSON here")
    parser.add_argument(
        "--data",
        type=Path,
        default=default_data_dir(),
        metavar="DIR",
        help="folder of data/cps JSON instances (generated instances when absent)",
    )
    parser.add_argument(
        "--backends",
        default="fast,numpy,casadi",
        help=f"comma-separated backends for the single-call figures ({', '.join(BACKENDS)})",
    )
    parser.add_argument(
        "--repeats", type=int, default=100, help="repetitions per instance of the fast backend"
    )


def _say(message: str) -> None:
    print(f"[bench solver] {message}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Measure and print a table; write ``--json`` when asked."""
    backends = [name.strip() for name in args.backends.split(",") if name.strip()]
    unknown = [name for name in backends if name not in BACKENDS]
    if unknown or not backends:
        print(
            f"footfall bench solver: --backends must list names from {', '.join(BACKENDS)}, "
            f"got {args.backends!r}",
            file=sys.stderr,
        )
        return 2
    if args.repeats < 1:
        print(f"footfall bench solver: --repeats must be >= 1, got {args.repeats}", file=sys.stderr)
        return 2
    try:
        problems = load_instances(args.data)
    except (OSError, ValueError, KeyError, TypeError) as error:
        print(
            f"footfall bench solver: cannot read instances in {args.data}: {error}", file=sys.stderr
        )
        return 2
    source = str(args.data)
    if not problems:
        problems = generated_problems(50, n=10, seed=20190101)
        source = "generated (50 feasible instances, n = 10; no data folder found)"
    n10 = [problem for problem in problems if problem.n == 10] or generated_problems(50)
    _say(f"{len(problems)} instances from {source}; {len(n10)} with n = 10")
    _say(f"fast backend compiled kernel: {fast.COMPILED}")
    figures: dict[str, Any] = {"instances": len(problems), "instances_n10": len(n10)}
    for backend in backends:
        get_backend(backend)
        repeats = args.repeats if backend == "fast" else max(1, args.repeats // 50)
        _say(f"single calls, backend {backend}, {repeats} x {len(n10)} ...")
        result = single_call(n10, backend, repeats)
        prefix = "" if backend == "fast" else f"{backend}_"
        figures[f"{prefix}single_us_median"] = result["median"]
        figures[f"{prefix}single_us_p99"] = result["p99"]
    for size in BATCH_SIZES:
        _say(f"batched, {size} problems ...")
        repeats = max(20, (20 * args.repeats * len(n10)) // (size * 10))
        figures[f"batch{size}_us_per_problem"] = batched(n10, size, repeats)
    iterations: list[int] = []
    optimal = 0
    for size_n in sorted({problem.n for problem in problems}):
        group = [problem for problem in problems if problem.n == size_n]
        delta, parameters = _batch_arguments(group)
        solution = BatchSolver(delta).solve(**parameters)
        iterations.extend(solution.iterations.tolist())
        optimal += int(np.sum(solution.optimal))
    figures["iterations_median"] = float(np.median(iterations))
    figures["iterations_max"] = int(np.max(iterations))
    figures["optimal"] = optimal
    _say("n = 20 against n = 10 on resampled instances ...")
    ten = [resampled(problem, 10) for problem in n10]
    twenty = [resampled(problem, 20) for problem in n10]
    ten_us, twenty_us = interleaved_ratio(ten, twenty, 256, max(40, args.repeats))
    figures["resampled_n10_batch256_us_per_problem"] = ten_us
    figures["resampled_n20_batch256_us_per_problem"] = twenty_us
    figures["n20_over_n10"] = (
        figures["resampled_n20_batch256_us_per_problem"]
        / figures["resampled_n10_batch256_us_per_problem"]
    )
    single_ten = single_call(ten, "fast", max(1, args.repeats // 2))["median"]
    single_twenty = single_call(twenty, "fast", max(1, args.repeats // 2))["median"]
    figures["n20_over_n10_single"] = single_twenty / single_ten
    figures["compiled"] = fast.COMPILED
    figures["source"] = source
    print(f"capture-problem solver, {len(n10)} instances with n = 10 ({source})")
    print(f"{'backend':<8} {'single median us':>17} {'single p99 us':>14}")
    for backend in backends:
        prefix = "" if backend == "fast" else f"{backend}_"
        print(
            f"{backend:<8} {figures[prefix + 'single_us_median']:>17.1f} "
            f"{figures[prefix + 'single_us_p99']:>14.1f}"
        )
    print(
        "fast backend, batched: "
        + ", ".join(
            f"B={size}: {figures[f'batch{size}_us_per_problem']:.2f} us/problem"
            for size in BATCH_SIZES
        )
    )
    print(
        f"iterations (all {len(problems)} instances): median {figures['iterations_median']:.0f}, "
        f"max {figures['iterations_max']}; optimal {optimal}/{len(problems)}"
    )
    print(
        f"n = 20 / n = 10 (resampled, batch 256): {figures['n20_over_n10']:.2f} "
        f"({figures['resampled_n20_batch256_us_per_problem']:.2f} / "
        f"{figures['resampled_n10_batch256_us_per_problem']:.2f} us); single call "
        f"{figures['n20_over_n10_single']:.2f}"
    )
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(figures, indent=1) + "\n", encoding="utf-8")
        except OSError as error:
            print(f"footfall bench solver: cannot write {args.json}: {error}", file=sys.stderr)
            return 2
        _say(f"wrote {args.json}")
    return 0
