"""``footfall bench viewer``: offscreen frame rate at 1280x720 with all overlays.

Renders a synthetic scene of N walking figures (``footfall.viewer.synthetic``,
19 segments each; the mesh body by default, ``--body boxes`` for the debug
view) through the real renderer into an offscreen EGL
framebuffer, every overlay on (grid, support polygons, footprints, plan,
ZMP, CoM, names, HUD), a new scene every frame (so every buffer is rewritten
each frame, as with a live server), and waits for the GPU (``ctx.finish``)
after each frame. The scenes are made before timing starts: the figure is
the viewer's, not the scene generator's.

Reported: frames per second (wall clock), milliseconds per frame (mean and
95th percentile), and the process CPU time per frame (Python plus the Mesa
llvmpipe worker threads, which is less sensitive to other processes on a
shared machine than the wall clock). Also the first frame, which the
warm-up leaves out of those: the first scene made, then drawn by a new
renderer (user colours assigned, buffers sized), as a viewer does when it
starts or when a user joins or leaves. ``--compare`` and ``--compare-body``
render the same frames with two renderers in alternating blocks (A, B, A, B,
...), so that both see the same state of a shared machine, and report each
one's frame rate, its spread over the blocks and the ratio.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from footfall.viewer.body_parts import BODIES

if TYPE_CHECKING:  # imported where used: moderngl and the renderer only when rendering
    import moderngl

    from footfall.state import SceneState
    from footfall.viewer.camera import Camera
    from footfall.viewer.headless import OffscreenTarget
    from footfall.viewer.overlays import OverlayToggles, ViewerStatus
    from footfall.viewer.renderer import FrameReport, Renderer

TARGETS_FPS = {"mesh": {16: 100.0, 64: 60.0}, "boxes": {16: 120.0, 64: 60.0}}
"""The issues' goals on this machine's software renderer, by body and avatar count."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``footfall bench viewer``."""
    parser.add_argument("--avatars", type=int, default=16, help="number of avatars in the scene")
    parser.add_argument("--seconds", type=float, default=5.0, help="how long to render, s")
    parser.add_argument("--width", type=int, default=1280, help="framebuffer width, px")
    parser.add_argument("--height", type=int, default=720, help="framebuffer height, px")
    parser.add_argument(
        "--body",
        choices=BODIES,
        default="mesh",
        help="how avatars are drawn: the humanoid mesh, or the debug view (--mesh segments)",
    )
    parser.add_argument(
        "--mesh",
        choices=("capsule", "box"),
        default="capsule",
        help="segment shape of --body boxes",
    )
    parser.add_argument("--samples", type=int, default=0, help="multisampling samples (0: none)")
    parser.add_argument(
        "--orbit",
        action="store_true",
        help="turn the camera a little every frame (the floor is then redrawn every frame)",
    )
    parser.add_argument(
        "--compare",
        action="store_true",
        help="also render the same frames without the crowd level of detail (every overlay "
        "for every avatar, as before it), interleaved in one run, and report the ratio",
    )
    parser.add_argument(
        "--compare-body",
        action="store_true",
        help="also render the same frames with the mesh body and with the boxes, "
        "interleaved in one run, and report both frame rates and their ratio",
    )
    parser.add_argument("--json", type=Path, default=None, metavar="OUT", help="write results here")


def _draw(
    renderer: Renderer,
    ctx: moderngl.Context,
    target: OffscreenTarget,
    scene: SceneState,
    camera: Camera,
    toggles: OverlayToggles,
    status: ViewerStatus,
) -> tuple[FrameReport, float]:
    """Draw one frame and wait for the GPU: the renderer's report and the wall-clock time, s."""
    start = time.perf_counter()
    report = renderer.render(
        target.framebuffer, scene, camera, toggles=toggles, status=status, now_s=start
    )
    ctx.finish()
    return report, time.perf_counter() - start


def _interleaved(
    ctx: Any, target: Any, scenes: list[Any], camera: Any, seconds: float, configs: dict[str, Any]
) -> dict[str, float]:
    """Frames per second of one renderer per config, rendered in alternating blocks.

    Returns:
        By config name: the frame rate over all its blocks, and under
        ``NAME_min`` / ``NAME_max`` the slowest and fastest block's.
    """
    from footfall.viewer.overlays import OverlayToggles, ViewerStatus
    from footfall.viewer.renderer import Renderer

    renderers = {name: Renderer(ctx, config) for name, config in configs.items()}
    toggles = OverlayToggles()
    status = ViewerStatus(source="bench", fps=0.0, scene_age_s=0.0)
    for renderer in renderers.values():  # warm up, as the main run does: first frames left out
        for scene in scenes[:3]:
            _draw(renderer, ctx, target, scene, camera, toggles, status)
    frames = dict.fromkeys(renderers, 0)
    spent = dict.fromkeys(renderers, 0.0)
    blocks: dict[str, list[float]] = {name: [] for name in renderers}
    block = max(seconds / 10.0, 0.2)
    deadline = time.perf_counter() + seconds
    while time.perf_counter() < deadline:
        for name, renderer in renderers.items():  # A, B, A, B, ...: the same machine state
            start = time.perf_counter()
            first = frames[name]
            while time.perf_counter() - start < block:
                scene = scenes[frames[name] % len(scenes)]
                _draw(renderer, ctx, target, scene, camera, toggles, status)
                frames[name] += 1
            took = time.perf_counter() - start
            spent[name] += took
            blocks[name].append((frames[name] - first) / took)
    for renderer in renderers.values():
        renderer.release()
    rates: dict[str, float] = {}
    for name in renderers:
        rates[name] = frames[name] / spent[name]
        rates[f"{name}_min"], rates[f"{name}_max"] = min(blocks[name]), max(blocks[name])
    return rates


def _compare(
    ctx: Any, target: Any, scenes: list[Any], camera: Any, args: argparse.Namespace
) -> dict[str, float]:
    """Frames per second with and without the crowd level of detail, interleaved in blocks."""
    from footfall.viewer.renderer import RendererConfig

    config = RendererConfig(mesh=args.mesh, body=args.body)
    rates = _interleaved(
        ctx, target, scenes, camera, args.seconds,
        {"fps": config, "fps_without_lod": replace(config, crowd_avatars=10**9)},
    )  # fmt: skip
    return {**rates, "ratio": rates["fps"] / rates["fps_without_lod"]}


def _compare_body(
    ctx: Any, target: Any, scenes: list[Any], camera: Any, args: argparse.Namespace
) -> dict[str, float]:
    """Frames per second of the mesh body and of the boxes, interleaved in blocks."""
    from footfall.viewer.renderer import RendererConfig

    rates = _interleaved(
        ctx, target, scenes, camera, args.seconds,
        {body: RendererConfig(mesh=args.mesh, body=body) for body in BODIES},
    )  # fmt: skip
    return {**rates, "ratio": rates["mesh"] / rates["boxes"]}


def _drawn(args: argparse.Namespace) -> str:
    return "mesh body" if args.body == "mesh" else f"boxes: {args.mesh} segments"


def _fail(message: str) -> int:
    print(f"footfall bench viewer: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    """Render for ``--seconds`` and report the frame rate."""
    if args.avatars < 0:
        return _fail(f"--avatars: expected >= 0, got {args.avatars}")
    if not 0.0 < args.seconds <= 3600.0:
        return _fail(f"--seconds: expected 0 < seconds <= 3600, got {args.seconds}")
    if args.width < 16 or args.height < 16:
        return _fail(f"--width/--height: expected >= 16, got {args.width}x{args.height}")
    from footfall.viewer.camera import Camera, framing
    from footfall.viewer.headless import HeadlessError, OffscreenTarget, standalone_context
    from footfall.viewer.overlays import OverlayToggles, ViewerStatus
    from footfall.viewer.renderer import Renderer, RendererConfig
    from footfall.viewer.synthetic import synthetic_scene

    period = 60
    print(f"making {period} scenes of {args.avatars} avatars ...", file=sys.stderr)
    scene_start = time.perf_counter()
    scenes = [synthetic_scene(args.avatars, 0.0, 0)]
    first_scene_s = time.perf_counter() - scene_start
    scenes += [synthetic_scene(args.avatars, k / 30.0, k) for k in range(1, period)]
    try:
        ctx = standalone_context()
    except HeadlessError as error:
        return _fail(str(error))
    target = OffscreenTarget(ctx, args.width, args.height, samples=args.samples)
    renderer = Renderer(ctx, RendererConfig(mesh=args.mesh, body=args.body))
    aspect = args.width / args.height
    points = [
        scene.avatars[user].segment_positions for scene in scenes[:1] for user in scene.avatars
    ]
    camera = framing(Camera(), np.concatenate(points) if points else np.zeros((0, 3)), aspect)
    toggles = OverlayToggles()
    status = ViewerStatus(source="bench", fps=0.0, scene_age_s=0.0)
    # the first frame assigns the colours and makes every buffer; then warm up:
    # shaders compiled, atlas filled, buffers sized
    _, first_render_s = _draw(renderer, ctx, target, scenes[0], camera, toggles, status)
    for k in range(1, 10):
        _draw(renderer, ctx, target, scenes[k % period], camera, toggles, status)
    times: list[float] = []
    report = None
    print(f"rendering {args.width}x{args.height} for {args.seconds:g} s ...", file=sys.stderr)
    cpu_start = time.process_time()
    start = time.perf_counter()
    while time.perf_counter() - start < args.seconds:
        index = len(times)
        if args.orbit:
            camera = camera.orbit(0.002, 0.0)
        fps = len(times) / max(time.perf_counter() - start, 1e-9)
        status = ViewerStatus(source="bench", fps=fps, scene_age_s=0.0)
        report, frame_s = _draw(
            renderer, ctx, target, scenes[index % period], camera, toggles, status
        )
        times.append(frame_s)
    elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    gl_error = ctx.error
    frame_ms = 1000.0 * np.asarray(times)
    result = {
        "avatars": args.avatars,
        "fps": len(times) / elapsed,
        "frames": len(times),
        "seconds": elapsed,
        "frame_ms_mean": float(frame_ms.mean()),
        "frame_ms_p95": float(np.percentile(frame_ms, 95)),
        "cpu_ms_per_frame": 1000.0 * cpu / len(times),
        "first_frame_ms": 1000.0 * (first_scene_s + first_render_s),
        "first_frame_scene_ms": 1000.0 * first_scene_s,
        "first_frame_render_ms": 1000.0 * first_render_s,
        "width": args.width,
        "height": args.height,
        "body": args.body,
        "mesh": args.mesh,
        "samples": args.samples,
        "orbit": bool(args.orbit),
        "segments": report.segments if report else 0,
        "ground_vertices": report.ground_vertices if report else 0,
        "text_quads": report.text_quads if report else 0,
        "gl_renderer": ctx.info.get("GL_RENDERER", ""),
        "gl_error": gl_error,
    }
    target_fps = TARGETS_FPS[args.body].get(args.avatars)
    if target_fps is not None:
        result["target_fps"] = target_fps
        result["meets_target"] = bool(result["fps"] >= target_fps)
    print(
        f"viewer {args.width}x{args.height}, {args.avatars} avatars ({result['segments']} segments,"
        f" {_drawn(args)}), all overlays: {result['fps']:.1f} FPS, "
        f"{result['frame_ms_mean']:.2f} ms/frame (p95 {result['frame_ms_p95']:.2f}), "
        f"CPU {result['cpu_ms_per_frame']:.2f} ms/frame, {result['gl_renderer']}"
        + (f", target {target_fps:.0f} FPS" if target_fps else "")
    )
    print(
        f"first frame {result['first_frame_ms']:.1f} ms: scene made "
        f"{result['first_frame_scene_ms']:.1f} ms, drawn by a new renderer "
        f"{result['first_frame_render_ms']:.1f} ms"
    )
    if args.compare:
        result["compare"] = _compare(ctx, target, scenes, camera, args)
        compare = result["compare"]
        print(
            f"same run, interleaved: crowd level of detail {compare['fps']:.1f} FPS, every "
            f"overlay {compare['fps_without_lod']:.1f} FPS: {compare['ratio']:.2f}x"
        )
    if args.compare_body:
        result["compare_body"] = _compare_body(ctx, target, scenes, camera, args)
        bodies = result["compare_body"]
        print(
            "same run, interleaved: "
            + ", ".join(
                f"{body} {bodies[body]:.1f} FPS (blocks {bodies[f'{body}_min']:.1f}-"
                f"{bodies[f'{body}_max']:.1f})"
                for body in ("mesh", "boxes")
            )
            + f": {bodies['ratio']:.2f}x"
        )
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    renderer.release()
    target.release()
    ctx.release()
    return 0 if gl_error == "GL_NO_ERROR" else 1
