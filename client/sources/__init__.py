"""Tracking sources: files, synthetic motions and a live tracker, one interface.

``open_source(spec)`` gives a ``FrameSource`` whose ``frames()`` are at the
client tick rate, repaired and flagged (``footfall.client.sources.repair``):

=============================================  ===============================
spec                                           source
=============================================  ===============================
``walk.csv``                                   tracking CSV (SPEC §9),
                                               ``footfall.client.sources.csv``
``walk.bvh`` / ``walk.bvh?scale=0.0254&up=y``  BVH, ``footfall.client.sources.bvh``
``walk.c3d`` / ``walk.c3d?scale=0.001``        C3D markers, ``footfall.client.sources.c3d``
``figure8``, ``standing``, ``figure8-height``,  synthetic motion,
``squat``, ``synthetic:figure8?speed=1.2``     ``footfall.client.sources.synthetic``
``dtrack://0.0.0.0:5000``                      live ART DTrack2 ASCII over UDP,
                                               ``footfall.client.sources.dtrack``
``natnet://239.255.42.99?waist=1&head=2&...``  live OptiTrack NatNet over UDP,
                                               ``footfall.client.sources.natnet``
=============================================  ===============================

``body_map`` maps the tracked parts (``head``, ``left_hand``, ``right_hand``,
``pelvis``; ``waist`` is accepted for ``pelvis``) to BVH joint names, C3D
marker names, DTrack body ids or Motive rigid-body ids; each module documents
its default table.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from urllib.parse import parse_qsl

from footfall.client.sources.base import FrameSource, RecordingSource, build_recording
from footfall.client.sources.repair import RepairConfig
from footfall.client.sources.synthetic import SYNTHETIC_MOTIONS, generate, parse_options
from footfall.client.tracking import TrackingRecording

__all__ = [
    "FrameSource",
    "RecordingSource",
    "RepairConfig",
    "SYNTHETIC_MOTIONS",
    "load_recording",
    "open_source",
]

FILE_SUFFIXES = (".csv", ".bvh", ".c3d")


def _parse_query(spec: str, query: str) -> dict[str, str]:
    if not query:
        return {}
    try:
        pairs = parse_qsl(query, keep_blank_values=True, strict_parsing=True)
    except ValueError:
        raise ValueError(f"spec: expected key=value options after '?', got {spec!r}") from None
    return dict(pairs)


def _describe() -> str:
    return (
        "a .csv, .bvh or .c3d file, a synthetic motion ("
        + ", ".join(SYNTHETIC_MOTIONS)
        + ", or synthetic:NAME?key=value), dtrack://HOST:PORT or natnet://HOST[:PORT]?waist=ID&..."
    )


def _no_body_map(body_map: Mapping[str, object] | None, kind: str) -> None:
    if body_map is not None:
        raise ValueError(f"body_map: not used by {kind} sources, got {dict(body_map)!r}")


def open_source(
    spec: str,
    *,
    rate_hz: float = 100.0,
    realtime: bool = False,
    seed: int = 0,
    body_map: Mapping[str, object] | None = None,
    repair: RepairConfig | None = None,
) -> FrameSource:
    """Open a tracking source.

    Args:
        spec: What to read (see the module docstring).
        rate_hz: Client tick rate the frames are resampled to, in Hz.
        realtime: Pace file and synthetic frames to the wall clock (a live
            source is always paced by its tick).
        seed: Seed of synthetic motions.
        body_map: Part name to BVH joint / C3D marker / DTrack body id / Motive
            rigid-body id.
        repair: Thresholds of the repair rules.

    Returns:
        The source.

    Raises:
        ValueError: On a spec that names no known source, a missing or
            malformed file, or bad options.
    """
    if not isinstance(spec, str) or not spec:
        raise ValueError(f"spec: expected {_describe()}, got {spec!r}")
    if not (isinstance(rate_hz, int | float) and 1.0 <= rate_hz <= 10000.0):
        raise ValueError(f"rate_hz: expected a number in [1, 10000], got {rate_hz!r}")
    repair = repair or RepairConfig()
    if spec.startswith("dtrack://"):
        from footfall.client.sources.dtrack import DTrackSource

        return DTrackSource.from_spec(spec, rate_hz=rate_hz, body_map=body_map, repair=repair)
    if spec.startswith("natnet://"):
        from footfall.client.sources.natnet import NatNetSource

        return NatNetSource.from_spec(spec, rate_hz=rate_hz, body_map=body_map, repair=repair)
    name, _, query = spec.partition("?")
    motion = name[len("synthetic:") :] if name.startswith("synthetic:") else name
    if motion in SYNTHETIC_MOTIONS or name.startswith("synthetic:"):
        _no_body_map(body_map, "synthetic")
        options = parse_options(motion, _parse_query(spec, query))
        motion_recording = generate(motion, options, rate_hz=rate_hz, seed=seed)
        recording, stats = build_recording(
            motion,
            motion_recording.times,
            motion_recording.positions,
            motion_recording.orientations,
            motion_recording.truth,
            rate_hz,
            repair,
        )
        return RecordingSource(recording, rate_hz, stats, realtime=realtime)
    path = Path(spec)
    if path.exists():
        query = ""
    else:
        path = Path(name)
    suffix = path.suffix.lower()
    if suffix not in FILE_SUFFIXES:
        raise ValueError(f"spec: expected {_describe()}, got {spec!r}")
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    options_map = _parse_query(spec, query)
    if suffix == ".csv":
        _no_body_map(body_map, "csv")
        if options_map:
            raise ValueError(f"spec: csv sources take no options, got {options_map!r}")
        from footfall.client.sources.csv import read_tracking_csv

        raw = read_tracking_csv(path)
    elif suffix == ".bvh":
        from footfall.client.sources.bvh import read_bvh_tracking

        raw = read_bvh_tracking(path, body_map=body_map, options=options_map)
    else:
        from footfall.client.sources.c3d import read_c3d_tracking

        raw = read_c3d_tracking(path, body_map=body_map, options=options_map)
    recording, stats = build_recording(
        path.stem, raw.times, raw.positions, raw.orientations, raw.truth, rate_hz, repair
    )
    return RecordingSource(recording, rate_hz, stats, realtime=realtime)


def load_recording(
    spec: str,
    *,
    rate_hz: float = 100.0,
    seed: int = 0,
    body_map: Mapping[str, object] | None = None,
) -> TrackingRecording:
    """The whole recording of a file or synthetic source, at ``rate_hz``.

    Raises:
        ValueError: As ``open_source``, and for a live source (no recording).
    """
    source = open_source(spec, rate_hz=rate_hz, seed=seed, body_map=body_map)
    recording = source.recording()
    source.close()
    if recording is None:
        raise ValueError(f"spec: expected a file or synthetic source, got the live source {spec!r}")
    return recording
