"""``footfall reconstruct``: legs (and body) for a whole tracking recording, with metrics.

Runs the avatar causally over every frame of a file or synthetic source,
writes the result (``footfall.evaluation.result`` ``.npz``), the metrics as JSON and,
on request, a BVH of the body.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from footfall.client.options import add_balance_arguments, add_body_arguments
from footfall.evaluation.reporting import ProgressBar, json_ready
from footfall.state import METHODS

REQUIRED_METRICS: tuple[str, ...] = (
    "frames",
    "duration_s",
    "contact_stability",
    "steps",
    "step_period_mean_s",
    "infeasible_fraction",
    "foot_skating_m",
    "bad_frames",
    "tick_ms_median",
    "tick_ms_p99",
    "upper_body_error_max_m",
    "upper_body_error_median_m",
    "upper_body_error_p95_m",
    "whole_body_balance",
)
"""Keys every METRICS.json has."""
LIKENESS_METRICS: tuple[str, ...] = (
    "truth_steps",
    "truth_contact_stability",
    "matched_steps",
    "matched_fraction",
    "phase_agreement",
    "timing_error_mean_s",
    "timing_error_signed_mean_s",
    "landing_error_mean_m",
    "foot_position_error_mean_m",
    "cadence_ratio",
    "step_count_ratio",
)
"""Keys a METRICS.json has besides when the input has recorded feet (SPEC §7)."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``footfall reconstruct``."""
    parser.description = (
        "Reconstruct balanced legs (and the body) from an upper-body tracking recording: "
        "a tracking CSV, BVH or C3D file, or a synthetic motion (figure8, standing, "
        "figure8-height, squat, or synthetic:NAME?key=value). The avatar runs causally, "
        "tick by tick, exactly as it would live."
    )
    parser.add_argument("input", metavar="INPUT", help="tracking file or synthetic motion name")
    parser.add_argument(
        "--method", choices=METHODS, default="cps", help="balance method (SPEC §4 and baselines)"
    )
    parser.add_argument("--out", required=True, metavar="RESULT.npz", help="result file to write")
    parser.add_argument(
        "--metrics", metavar="METRICS.json", help="write the metrics here (also printed)"
    )
    parser.add_argument("--rate", type=float, default=100.0, metavar="HZ", help="tick rate, Hz")
    parser.add_argument("--user", default="operator", help="user name stored in the result")
    parser.add_argument("--bvh", metavar="OUT.bvh", help="also write the body motion as BVH")
    parser.add_argument(
        "--gltf",
        metavar="OUT.glb",
        help="also write a skinned, animated body as binary glTF 2.0 (Blender, Unity, three.js)",
    )
    parser.add_argument(
        "--plots",
        metavar="DIR",
        help="also draw the run as footfall eval does: ZMP against the contact area, "
        "contact stability over time, and the CoM height where it varies (PNG files)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of synthetic motions")
    add_balance_arguments(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    add_body_arguments(parser, "over the whole recording, before the run")


def _fail(message: str) -> int:
    print(f"footfall reconstruct: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    """Run ``footfall reconstruct``; returns the exit code (2 on bad input)."""
    # the avatar (solver, body) is imported here: ``footfall reconstruct --help`` stays fast
    from footfall.client import body_options
    from footfall.client.avatar import AvatarConfig
    from footfall.client.sources import open_source
    from footfall.evaluation.reconstruct import reconstruct
    from footfall.evaluation.result import save_result

    try:
        config = AvatarConfig(
            user=args.user,
            method=args.method,
            rate_hz=args.rate,
            landing_rule=args.landing_rule,
            standing_com=args.standing_com,
        ).with_profile(body_options.given_profile(args, args.input))
    except ValueError as error:
        return _fail(str(error))
    out = Path(args.out)
    if out.suffix != ".npz":
        return _fail(f"--out: expected a .npz file name, got {args.out!r}")
    if args.bvh:
        try:
            from footfall.client.bvh_export import write_bvh
        except ModuleNotFoundError:
            return _fail("--bvh: this build has no footfall.client.bvh_export")
    if args.gltf and Path(args.gltf).suffix.lower() != ".glb":
        return _fail(f"--gltf: expected a .glb file name, got {args.gltf!r}")
    try:
        source = open_source(args.input, rate_hz=args.rate, seed=args.seed)
        try:
            frames = list(source.frames())
        finally:
            source.close()
    except ValueError as error:
        return _fail(str(error))
    if not frames:
        return _fail(f"{args.input}: no tracking frames")
    if body_options.wants_measurement(args):
        try:
            calibration = body_options.measure(args, frames, args.input, config.ground_z)
        except ValueError as error:
            return _fail(f"measuring the operator: {error}")
        config = config.with_profile(calibration.profile)
        print(f"footfall reconstruct: {calibration.describe()}", file=sys.stderr)
    else:
        print(f"footfall reconstruct: body {config.profile.describe()}", file=sys.stderr)
    try:
        written = body_options.save_if_asked(args, config.profile)
    except OSError as error:
        return _fail(f"--save-profile: {error}")
    if written:
        print(f"footfall reconstruct: wrote {written}", file=sys.stderr)
    try:
        result = reconstruct(frames, config, ProgressBar(out.stem, enabled=not args.quiet))
    except ValueError as error:
        return _fail(str(error))
    save_result(out, result.skeleton, result.states, result.metrics)
    metrics = json_ready({**result.metrics, **config.profile.sizes()})
    text = json.dumps(metrics, indent=2, sort_keys=True)
    if args.metrics:
        path = Path(args.metrics)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n")
    if args.bvh:
        write_bvh(args.bvh, result.skeleton, result.poses, 1.0 / args.rate)
    if args.gltf:
        from footfall.client.gltf_export import write_gltf

        write_gltf(args.gltf, result.skeleton, result.poses, 1.0 / args.rate)
    if args.plots:
        from footfall.evaluation.eval_plots import plot_run

        for path in plot_run(Path(args.plots), out.stem, args.input, args.method, result.trace):
            print(f"footfall reconstruct: wrote {path}", file=sys.stderr)
    print(text)
    return 0
