"""``footfall viewer``: show the scene of a server, a scene recording or a result.

Without output options it opens an interactive window (``footfall.viewer.window``,
which needs a display); ``--headless``, ``--out``, ``--video`` or
``--snapshot`` render offscreen through EGL instead (``footfall.viewer.headless``),
which works without any display (Mesa llvmpipe).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from footfall.viewer.body_parts import BODIES
from footfall.viewer.overlays import OverlayToggles

if TYPE_CHECKING:
    from footfall.latency import LatencyTracker

OVERLAYS = tuple(OverlayToggles.__dataclass_fields__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall viewer``."""
    parser.description = (
        "Show every avatar of a live server's scene, of a scene recording (footfall "
        "server --record) or of a reconstruct result (.npz): a humanoid body per avatar "
        "(shirt in the user's colour, trousers a darker shade, skin, shoes; --body boxes "
        "shows the segments instead), floor grid, support polygons (green while the ZMP is inside, "
        "red outside), the measured ZMP, CoM projection, footprints of the last steps, "
        "planned landing points, names and a HUD. Opens a window, or renders offscreen "
        "with --headless / --out / --video / --snapshot."
    )
    parser.epilog = (
        "Window: left drag orbits, right (or middle) drag pans, the wheel zooms; F follows "
        "the next avatar (then all again), A frames all avatars, G grid, P support polygons, "
        "T footprints, L planned landings, Z ZMP, C CoM, N names, H HUD, B body (mesh or "
        "boxes), S saves a snapshot, "
        "Space pauses a file, Left/Right seek it by 5 s, Esc or Q quits."
    )
    parser.add_argument(
        "file",
        nargs="?",
        type=Path,
        default=None,
        metavar="FILE",
        help="scene recording or reconstruct result (.npz) to show instead of a server",
    )
    parser.add_argument(
        "--server",
        default=None,
        metavar="HOST[:PORT]",
        help="server to show (base port; default: this machine's default server)",
    )
    parser.add_argument(
        "--curve",
        "--curve-dir",
        dest="curve_dir",
        type=Path,
        default=None,
        metavar="DIR",
        help="footfall keys folder for a CURVE server (the same flag as server, client and probe)",
    )
    parser.add_argument(
        "--key",
        default="viewer",
        metavar="NAME",
        help="with --curve: the viewer pair NAME.key_secret, allow-listed in the server's "
        "authorized-viewers/ (footfall keys DIR --viewer NAME; default: viewer)",
    )
    parser.add_argument(
        "--headless", action="store_true", help="render offscreen (EGL) instead of a window"
    )
    parser.add_argument("--frames", type=int, default=None, help="headless: frames to render")
    parser.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="headless: seconds to render (at --fps); window: close after this long",
    )
    parser.add_argument(
        "--out", type=Path, default=None, metavar="DIR", help="write PNG frames into DIR"
    )
    parser.add_argument(
        "--video", type=Path, default=None, metavar="OUT.mp4", help="encode an H.264 video"
    )
    parser.add_argument(
        "--snapshot",
        type=Path,
        default=None,
        metavar="FILE.png",
        help="write one PNG (alone: one frame, then exit; with other outputs: the last frame)",
    )
    parser.add_argument("--fps", type=float, default=30.0, help="headless frame rate, frames/s")
    parser.add_argument(
        "--latency",
        type=Path,
        default=None,
        metavar="FILE.json",
        help="headless, live: write motion-to-photon figures (tracking sample to the frame "
        "that first shows it, per stage and per avatar, ms) to FILE when done",
    )
    parser.add_argument("--width", type=int, default=1280, help="image or window width, px")
    parser.add_argument("--height", type=int, default=720, help="image or window height, px")
    parser.add_argument(
        "--samples", type=int, default=4, help="multisampling samples (0: none, faster)"
    )
    parser.add_argument(
        "--body",
        choices=BODIES,
        default="mesh",
        help="how avatars are drawn: mesh (a humanoid body made from the skeleton's segment "
        "lengths and radii) or boxes (the debug view: every segment as --mesh)",
    )
    parser.add_argument(
        "--mesh",
        choices=("capsule", "box"),
        default="capsule",
        help="segment shape of --body boxes",
    )
    parser.add_argument("--follow", default=None, metavar="USER", help="camera follows USER")
    parser.add_argument(
        "--start",
        type=float,
        default=None,
        metavar="S",
        help="file: start S seconds in (default 0; for a snapshot alone, the middle)",
    )
    parser.add_argument("--speed", type=float, default=1.0, help="file: playback speed")
    parser.add_argument(
        "--wait",
        type=float,
        default=10.0,
        metavar="S",
        help="headless, live: wait up to S seconds for the first scene",
    )
    parser.add_argument(
        "--hide",
        default="",
        metavar="LIST",
        help=f"comma-separated overlays to hide: {', '.join(OVERLAYS)}",
    )


def _fail(message: str) -> int:
    print(f"footfall viewer: {message}", file=sys.stderr)
    return 2


def _write_latency(path: Path, tracker: LatencyTracker) -> None:
    import json

    summary = tracker.summary()
    path.write_text(json.dumps(summary, indent=2) + "\n")
    total = summary["stages"]["motion_to_photon"]
    print(
        f"footfall viewer: motion-to-photon p50 {total['p50_ms']} ms, p99 {total['p99_ms']} ms "
        f"over {summary['drawn_states']} drawn states; written to {path}",
        file=sys.stderr,
    )


def _toggles(hide: str) -> OverlayToggles:
    toggles = OverlayToggles()
    for name in (part.strip() for part in hide.split(",")):
        if not name:
            continue
        if name not in OVERLAYS:
            raise ValueError(
                f"--hide: unknown overlay {name!r} (choose from {', '.join(OVERLAYS)})"
            )
        if getattr(toggles, name):
            toggles = toggles.toggled(name)
    return toggles


def has_display() -> bool:
    """Whether a window can be opened here (an X11 or Wayland display is set)."""
    if sys.platform in ("win32", "darwin"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args: argparse.Namespace) -> int:
    """Open the window or render headless; 2 for bad arguments or files."""
    from footfall.viewer.renderer import RendererConfig

    if args.file is not None and args.server is not None:
        return _fail("give either FILE or --server, not both")
    if args.width < 16 or args.height < 16:
        return _fail(f"--width/--height: expected >= 16 px, got {args.width}x{args.height}")
    if args.samples < 0:
        return _fail(f"--samples: expected >= 0, got {args.samples}")
    if args.frames is not None and args.seconds is not None:
        return _fail("give either --frames or --seconds, not both")
    if args.wait < 0:
        return _fail(f"--wait: expected >= 0, got {args.wait}")
    try:
        toggles = _toggles(args.hide)
    except ValueError as error:
        return _fail(str(error))
    config = RendererConfig(body=args.body, mesh=args.mesh)
    headless = args.headless or any(
        output is not None for output in (args.out, args.video, args.snapshot)
    )
    if headless and args.out is None and args.video is None and args.snapshot is None:
        return _fail(
            "--headless needs an output: --out DIR, --video OUT.mp4 or --snapshot FILE.png"
        )
    if args.video is not None and (args.width % 2 or args.height % 2):
        return _fail(
            f"--video: expected an even --width and --height, got {args.width}x{args.height}"
        )
    if args.video is not None and args.video.suffix.lower() != ".mp4":
        return _fail(f"--video: expected a .mp4 file name, got {args.video}")
    live = args.file is None
    if args.latency is not None and not (headless and live):
        return _fail("--latency: only for a headless viewer of a live server (--server)")
    if headless and live and (args.out is not None or args.video is not None):
        if args.frames is None and args.seconds is None:
            return _fail("a live server needs --frames N or --seconds S with --out or --video")
    if not headless and not has_display():
        return _fail(
            "no display for a window (DISPLAY is not set); render offscreen with "
            "--snapshot FILE.png, --video OUT.mp4 or --out DIR"
        )
    from footfall.latency import LatencyTracker
    from footfall.viewer.sources import LiveSource, open_file

    tracker = LatencyTracker() if args.latency is not None else None
    try:
        source = (
            open_file(args.file)
            if args.file is not None
            else LiveSource(args.server, args.curve_dir, args.key, tracker=tracker)
        )
    except ValueError as error:
        return _fail(str(error))
    try:
        if headless:
            from footfall.viewer.headless import HeadlessError, HeadlessOptions, run_headless

            try:
                options = HeadlessOptions(
                    width=args.width,
                    height=args.height,
                    samples=args.samples,
                    fps=args.fps,
                    frames=args.frames,
                    seconds=args.seconds,
                    out_dir=args.out,
                    video=args.video,
                    snapshot=args.snapshot,
                    follow=args.follow,
                    start_s=args.start,
                    speed=args.speed,
                    wait_s=args.wait,
                    toggles=toggles,
                )
            except ValueError as error:
                return _fail(str(error))
            try:
                status = run_headless(source, options, config)
            except HeadlessError as error:
                return _fail(str(error))
            if tracker is not None:
                _write_latency(args.latency, tracker)
            return status
        from footfall.viewer.window import WindowOptions, run_window

        return run_window(
            source,
            WindowOptions(
                width=args.width,
                height=args.height,
                samples=args.samples,
                follow=args.follow,
                speed=args.speed,
                start_s=args.start or 0.0,
                seconds=args.seconds,
                toggles=toggles,
            ),
            config,
        )
    finally:
        source.close()
