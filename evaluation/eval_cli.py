"""``footfall eval``: the paper's experiments (Section 5) and every clip, every method.

Experiments (SPEC §7): the ideal double loop (synthetic figure-eight), the
motion-capture double loop, motion-capture standing balance, and the double
loop with CoM height variations up to 0.25 m; plus synthetic standing and
squats, plus every tracking clip found in the data folder. Each runs with
``cps``, ``cps-fixed``, ``capture-point`` and ``procedural``. Writes
``results.json``, ``report.md`` (tables, likeness to the recorded feet and
targets) and plots in the manner of the paper's Figures 9-16, plus footstep
plots against the recorded feet, into the output folder.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from footfall.client.options import add_balance_arguments, add_body_arguments
from footfall.evaluation.experiments import (
    Experiment,
    clip_experiments,
    synthetic_experiments,
)
from footfall.evaluation.likeness_report import (
    FIGURES,
    method_means,
    per_run_table,
    with_recorded_feet,
)
from footfall.evaluation.reporting import ProgressBar, json_ready
from footfall.state import METHODS

if TYPE_CHECKING:  # the avatar, the metrics and scipy are imported when a command runs
    from footfall.client.avatar import AvatarConfig
    from footfall.client.profile import BodyProfile
    from footfall.client.tracking import TrackingFrame
    from footfall.evaluation.metrics import Trace

WALKING_STABILITY_TARGET = 0.95
STANDING_STABILITY_TARGET = 0.98
SPURIOUS_STEPS_TARGET_PER_17S = 1.0
SKATING_TARGET_M = 0.005
STEP_RATIO_RANGE = (0.8, 1.25)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``footfall eval``."""
    parser.description = (
        "Run the paper's experiments (ideal and motion-capture double loop, standing "
        "balance, height variation) and every clip of the data folder with every "
        "method; write results.json, report.md and plots like the paper's Figures 9-16."
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument(
        "--data", metavar="DIR",
        help="folder searched recursively for tracking clips (.csv, .bvh, .c3d), "
        "e.g. ../shared/data/mocap; without it only the synthetic experiments run",
    )
    parser.add_argument(
        "--methods", nargs="+", choices=METHODS, default=list(METHODS), help="methods to run"
    )
    parser.add_argument(
        "--only", nargs="+", metavar="NAME", help="run only the experiments with these names"
    )
    parser.add_argument(
        "--duration", type=float, metavar="S",
        help="length of the synthetic motions, s (their defaults otherwise)",
    )
    parser.add_argument(
        "--seeds", type=int, default=1, metavar="N",
        help="run the synthetic experiments with seeds 0..N-1 and report the spread of their "
        "contact stability (tables and plots show seed 0); default 1",
    )
    add_balance_arguments(parser)
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--markdown", action="store_true",
        help="also print the likeness to the recorded feet as Markdown on stdout: one row per "
        "clip (cps / the best other method) and the means per method (the README's table)",
    )
    add_body_arguments(
        parser, "per recording: every clip and every seed of a synthetic motion", save=False
    )


def _fail(message: str) -> int:
    print(f"footfall eval: {message}", file=sys.stderr)
    return 2


def _synthetic(experiment: Experiment) -> bool:
    return experiment.spec.startswith("synthetic:")


def seed_spread(values: list[float | None]) -> dict[str, object]:
    """Mean, min and max of one method's contact stability over seeds 0..N-1.

    Args:
        values: Contact stability per seed (``None`` where it was undefined).

    Returns:
        ``{"contact_stability": values, "mean": m, "min": lo, "max": hi}``,
        the statistics over the defined values (``None`` when there is none).
    """
    defined = [float(value) for value in values if value is not None]
    return {
        "contact_stability": values,
        "mean": float(np.mean(defined)) if defined else None,
        "min": min(defined) if defined else None,
        "max": max(defined) if defined else None,
    }


def body_profile(
    args: argparse.Namespace, frames: Sequence[TrackingFrame], spec: str
) -> BodyProfile:
    """The avatar's body for one recording: measured from it, or as the flags give it.

    Raises:
        ValueError: the recording has too few upright samples to measure, or a bad
            profile file.
    """
    from footfall.client import body_options

    if body_options.wants_measurement(args):
        return body_options.measure(args, frames, spec).profile
    return body_options.given_profile(args, spec)


def _avatar_config(args: argparse.Namespace, method: str, body: BodyProfile) -> AvatarConfig:
    from footfall.client.avatar import AvatarConfig

    return AvatarConfig(
        method=method,
        landing_rule=args.landing_rule,
        standing_com=args.standing_com,
    ).with_profile(body)


def run(args: argparse.Namespace) -> int:
    """Run ``footfall eval``; 0, 1 when some recordings could not be read, 2 on bad input."""
    from footfall.client.sources import open_source
    from footfall.evaluation.reconstruct import reconstruct

    out = Path(args.out)
    experiments = synthetic_experiments(args.duration)
    if args.duration is not None and not (1.0 <= args.duration <= 600.0):
        return _fail(f"--duration: expected a length in [1, 600] s, got {args.duration}")
    if not 1 <= args.seeds <= 100:
        return _fail(f"--seeds: expected a count in [1, 100], got {args.seeds}")
    if args.data:
        data = Path(args.data)
        if not data.is_dir():
            return _fail(f"--data: no such folder {data}")
        experiments += clip_experiments(data)
    if args.only:
        unknown = sorted(set(args.only) - {experiment.name for experiment in experiments})
        if unknown:
            names = ", ".join(experiment.name for experiment in experiments)
            return _fail(f"--only: unknown experiment {', '.join(unknown)} (choose from {names})")
        experiments = [experiment for experiment in experiments if experiment.name in args.only]
    if args.profile is not None:
        from footfall.client import body_options

        try:
            body_options.given_profile(args, "")
        except ValueError as error:
            return _fail(str(error))
    out.mkdir(parents=True, exist_ok=True)
    seeded = [experiment for experiment in experiments if _synthetic(experiment)]
    skipped: list[dict[str, str]] = []
    total = (len(experiments) + (args.seeds - 1) * len(seeded)) * len(args.methods)
    results: list[dict[str, object]] = []
    started = time.perf_counter()
    done = 0
    for experiment in experiments:
        try:
            source = open_source(experiment.spec)
            frames = list(source.frames())
            source.close()
            body = body_profile(args, frames, experiment.spec)
        except ValueError as error:
            # one unreadable clip costs only itself: reported, skipped, the rest evaluated
            print(f"footfall eval: skipping {experiment.name}: {error}", file=sys.stderr)
            skipped.append({"name": experiment.name, "spec": experiment.spec, "reason": str(error)})
            done += len(args.methods) * (args.seeds if _synthetic(experiment) else 1)
            continue
        traces: dict[str, Trace] = {}
        runs: dict[str, dict[str, float | None]] = {}
        for method in args.methods:
            label = f"[{done + 1}/{total}] {experiment.name} {method}"
            config = _avatar_config(args, method, body)
            result = reconstruct(frames, config, ProgressBar(label, enabled=not args.quiet))
            traces[method] = result.trace
            runs[method] = json_ready(result.metrics)
            done += 1
        spread: dict[str, dict[str, object]] = {}
        if args.seeds > 1 and _synthetic(experiment):
            values = {method: [runs[method].get("contact_stability")] for method in args.methods}
            for seed in range(1, args.seeds):
                seeded_source = open_source(experiment.spec, seed=seed)
                seeded_frames = list(seeded_source.frames())
                seeded_source.close()
                try:
                    seeded_body = body_profile(args, seeded_frames, experiment.spec)
                except ValueError as error:
                    return _fail(f"{experiment.name} seed {seed}: {error}")
                for method in args.methods:
                    label = f"[{done + 1}/{total}] {experiment.name} {method} seed {seed}"
                    config = _avatar_config(args, method, seeded_body)
                    result = reconstruct(
                        seeded_frames, config, ProgressBar(label, enabled=not args.quiet)
                    )
                    values[method].append(json_ready(result.metrics).get("contact_stability"))
                    done += 1
            spread = {method: seed_spread(values[method]) for method in args.methods}
        if not args.no_plots:
            from footfall.evaluation.eval_plots import plot_experiment, plot_footsteps

            plot_experiment(out, experiment, traces)
            plot_footsteps(out, experiment, traces)
        results.append(
            {
                "name": experiment.name,
                "title": experiment.title,
                "spec": experiment.spec,
                "kind": experiment.kind,
                "paper": experiment.paper,
                "body": body.sizes(),
                "runs": runs,
                **({"seeds": spread} if spread else {}),
            }
        )
    document = {
        "command": "footfall eval " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 else "",
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(),
        "wall_time_s": time.perf_counter() - started,
        "avatar": {
            "height_m": "measured" if args.height is None else args.height,
            "profile": args.profile,
            "calibrate": args.calibrate,
            "landing_rule": args.landing_rule,
            "standing_com": args.standing_com,
        },
        "targets": {
            "walking_contact_stability": WALKING_STABILITY_TARGET,
            "standing_contact_stability": STANDING_STABILITY_TARGET,
            "spurious_steps_per_17s": SPURIOUS_STEPS_TARGET_PER_17S,
            "foot_skating_m": SKATING_TARGET_M,
            "step_count_ratio": list(STEP_RATIO_RANGE),
        },
        "experiments": results,
        "skipped": skipped,
    }
    (out / "results.json").write_text(json.dumps(document, indent=2) + "\n")
    text = report(results, args.methods, landing_rule=args.landing_rule,
                  standing_com=args.standing_com)
    if skipped:
        text += "\n## Skipped recordings\n\n" + "".join(
            f"- `{entry['name']}` ({entry['spec']}): {entry['reason']}\n" for entry in skipped
        )
    (out / "report.md").write_text(text)
    if not args.no_plots and results:
        from footfall.evaluation.eval_plots import plot_likeness_summary, plot_summary

        plot_summary(out, results, args.methods)
        plot_likeness_summary(out, results, args.methods)
    if args.markdown:
        from footfall.evaluation.likeness_report import fit_table, short_table

        print(short_table(results, args.methods), end="")
        if "cps" in args.methods:
            print("\nThe body, measured per recording, and its upper body on the trackers (cps):\n")
            print(fit_table(results), end="")
    if not args.quiet:
        print(f"wrote {out / 'results.json'}, {out / 'report.md'} and plots", file=sys.stderr)
    if skipped:
        print(
            f"footfall eval: {len(skipped)} of {len(experiments)} recordings skipped "
            f"({', '.join(entry['name'] for entry in skipped)}); see results.json",
            file=sys.stderr,
        )
        return 1
    return 0


def _cell(value: object, digits: int = 3, scale: float = 1.0) -> str:
    if not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        return "–"
    return f"{float(value) * scale:.{digits}f}"


def target_checks(kind: str, metrics: dict[str, float | None]) -> list[tuple[str, bool]]:
    """The targets that apply to one cps run and whether each is met."""
    def number(key: str) -> float:
        value = metrics.get(key)
        return float(value) if isinstance(value, (int, float)) else math.nan

    stability = number("contact_stability")
    checks = []
    if kind == "standing":
        checks.append((f"stability >= {STANDING_STABILITY_TARGET}",
                       stability >= STANDING_STABILITY_TARGET))
    else:
        checks.append((f"stability >= {WALKING_STABILITY_TARGET}",
                       stability >= WALKING_STABILITY_TARGET))
    spurious = number("spurious_steps_per_17s")
    if math.isfinite(spurious) and number("standing_s") >= 3.0:
        checks.append(("<= 1 step / 17 s standing", spurious <= SPURIOUS_STEPS_TARGET_PER_17S))
    checks.append(("skating <= 5 mm", number("foot_skating_m") <= SKATING_TARGET_M))
    ratio = number("step_count_ratio")
    if kind == "walking" and math.isfinite(ratio):
        low, high = STEP_RATIO_RANGE
        checks.append((f"steps {low}-{high}x truth", low <= ratio <= high))
    return checks


def _beyond_ceiling(kind: object, metrics: dict[str, float | None]) -> str:
    """Why a missed stability target could not be met by placement alone, if so."""
    target = STANDING_STABILITY_TARGET if kind == "standing" else WALKING_STABILITY_TARGET
    ceiling = metrics.get("contact_stability_ceiling")
    if not isinstance(ceiling, (int, float)) or not ceiling < target:
        return ""
    recorded = metrics.get("truth_contact_stability_ceiling")
    text = f" (ceiling {ceiling:.3f} with this timing"
    if isinstance(recorded, (int, float)) and math.isfinite(recorded):
        text += f", {recorded:.3f} with the recorded feet's"
    return text + ")"


def report(
    results: Iterable[dict[str, object]],
    methods: list[str],
    landing_rule: str = "rhythm",
    standing_com: str = "upper-body",
) -> str:
    """The markdown report: one table of every run, then the cps targets.

    Args:
        results: The experiments of ``results.json``.
        methods: The methods run, in table order.
        landing_rule: The gait's landing rule of every run (stated in the report).
        standing_com: The standing test of every run (stated in the report).
    """
    rows = list(results)
    lines = [
        "# Footfall evaluation",
        "",
        f"Every method ran with landing rule `{landing_rule}` and standing test "
        f"`{standing_com}` (the paper's configuration: `--landing-rule plan "
        "--standing-com waist`).",
        "",
        "Contact stability uses the fixed reference estimator of SPEC §7 (waist resampled to "
        "100 Hz, zero-phase 2nd-order Butterworth at 6 Hz, central differences). Steps per "
        "17 s count avatar landings while the operator stands (no recorded step, or a still "
        "waist without recorded feet).",
        "",
        "`ceiling` is the most any placement of the soles could score with the run's own step "
        "timing (every double-support tick counted as covered, each stance's sole free in "
        "position and yaw; `footfall.evaluation.ceiling`); `recorded ceiling` the same for the "
        "recorded "
        "feet's timing. A target above the ceiling cannot be met by placing the feet "
        "elsewhere, only by stepping at other times.",
        "",
        "`height m` is the avatar's (`--height`; measured per recording with `auto`, "
        "`footfall.client.calibration`).",
        "",
        "| experiment | kind | paper | height m | method | contact stability | ceiling | "
        "recorded ceiling | steps | truth steps | ratio | spurious / 17 s | skating mm | "
        "infeasible | landing err m | tick ms median |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        runs = cast(dict[str, dict[str, float | None]], row["runs"])
        body = cast(dict[str, float | None], row.get("body", {}))
        for method in methods:
            metrics = runs.get(method, {})
            lines.append(
                "| "
                + " | ".join(
                    [
                        str(row["name"]),
                        str(row["kind"]),
                        str(row["paper"]) or "–",
                        _cell(body.get("height_m"), 2),
                        method,
                        _cell(metrics.get("contact_stability")),
                        _cell(metrics.get("contact_stability_ceiling")),
                        _cell(metrics.get("truth_contact_stability_ceiling")),
                        _cell(metrics.get("steps"), 0),
                        _cell(metrics.get("truth_steps"), 0),
                        _cell(metrics.get("step_count_ratio"), 2),
                        _cell(metrics.get("spurious_steps_per_17s"), 1),
                        _cell(metrics.get("foot_skating_m"), 1, 1000.0),
                        _cell(metrics.get("infeasible_fraction")),
                        _cell(metrics.get("landing_error_mean_m")),
                        _cell(metrics.get("tick_ms_median"), 2),
                    ]
                )
                + " |"
            )
    spread_rows = [row for row in rows if row.get("seeds")]
    if spread_rows:
        lines += [
            "",
            "## Seed spread of contact stability (synthetic experiments)",
            "",
            "| experiment | method | seeds | mean | min | max |",
            "|---|---|---|---|---|---|",
        ]
        for row in spread_rows:
            seeds = cast(dict[str, dict[str, object]], row["seeds"])
            for method in methods:
                if method not in seeds:
                    continue
                figures = seeds[method]
                count = len(cast(list[object], figures["contact_stability"]))
                lines.append(
                    f"| {row['name']} | {method} | {count} | "
                    + " | ".join(
                        _cell(cast(float | None, figures[key])) for key in ("mean", "min", "max")
                    )
                    + " |"
                )
    if with_recorded_feet(rows):
        lines += [
            "",
            "## Likeness to the recorded feet",
            "",
            "Phase agreement: the share of time each avatar foot is down exactly when the "
            "recorded foot is flat (both feet). Touchdown error: mean |Δt| of the matched steps "
            "(same foot, landing within 0.4 s); signed: positive when the avatar lands late. "
            "Ankle error: avatar ankle to recorded ankle, mean over frames. Cadence ratio: the "
            "avatar's steps per second over the recorded ones while walking. Own balance: the "
            "ZMP of the avatar's whole-body CoM inside its own support.",
            "",
            per_run_table(rows, methods).rstrip("\n"),
            "",
            "Means over the walking clips with recorded feet:",
            "",
            "| method | " + " | ".join(f.label for f in FIGURES) + " |",
            "|---|" + "---|" * len(FIGURES),
        ]
        means = method_means(rows, methods)
        for method in methods:
            lines.append(
                f"| {method} | "
                + " | ".join(_cell(means[method][f.key], f.digits) for f in FIGURES)
                + " |"
            )
    lines += ["", "## Targets (cps)", "", "| experiment | target | met |", "|---|---|---|"]
    for row in rows:
        runs = cast(dict[str, dict[str, float | None]], row["runs"])
        if "cps" not in runs:
            continue
        for label, met in target_checks(str(row["kind"]), runs["cps"]):
            verdict = "yes" if met else "**no**"
            if not met and label.startswith("stability"):
                verdict += _beyond_ceiling(row["kind"], runs["cps"])
            lines.append(f"| {row['name']} | {label} | {verdict} |")
        stabilities = {
            method: runs[method].get("contact_stability") for method in methods if method in runs
        }
        others = [value for method, value in stabilities.items() if method != "cps"]
        cps = stabilities.get("cps")
        if others and isinstance(cps, (int, float)):
            numbers = [float(v) for v in others if isinstance(v, (int, float))]
            if all(cps > v for v in numbers):
                verdict = "yes"
            elif all(cps >= v for v in numbers):
                verdict = "tie"
            else:
                verdict = "**no**"
            lines.append(f"| {row['name']} | cps beats the baselines | {verdict} |")
    return "\n".join(lines) + "\n"
