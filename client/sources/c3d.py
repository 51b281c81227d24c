"""C3D marker files as tracking input (read and written with ``ezc3d``).

Each part's position is the centroid of a group of markers (``DEFAULT_MARKERS``:
per part, candidate groups tried in order; the first group whose markers
all exist in the file is used). A frame where a marker of the group is not
tracked (NaN or a negative residual) leaves the part NaN there, for the
shared repair rules to hold. Labels match case-insensitively, and a Vicon
subject prefix (``"Anna:LASI"``) is ignored. ``body_map`` overrides a part
with a marker name or a list of marker names (their centroid).

Default groups: Vicon Plug-in Gait (head ``LFHD RFHD LBHD RBHD``, hands
``LWRA LWRB`` / ``RWRA RWRB``, pelvis ``LASI RASI LPSI RPSI`` or
``LASI RASI SACR``, ankles ``LANK``/``RANK``, toes ``LTOE``/``RTOE``) and the
MoCap Toolbox names (``Head_FL Head_FR Head_BL Head_BR``, ``Hip_FL ...``).

Orientations (head and pelvis only; hands NaN) come from the same marker
groups where they are known (``MARKER_FRAMES``): y = mean(left markers) −
mean(right markers), x = mean(front) − mean(back) made orthogonal to y,
z = x × y. They are not levelled: a pelvis marker plane (ASIS below PSIS)
is typically pitched 10–15° forward, a head band likewise; heading is
unaffected.

Units from ``POINT:UNITS`` (``mm``, ``cm``, ``m``; option ``scale`` in
metres per unit overrides). Axes: the laboratory frame of a C3D file is
usually Z up (``up="z"``, default); ``up="y"`` maps ``(x, y, z)`` to
``(x, -z, y)``. Heights are kept (``floor="none"``, default) or shifted so
the lowest ankle/toe marker is 0 (``floor="feet"``).
Options of a spec ``walk.c3d?key=value``: ``scale``, ``up``, ``floor``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from footfall.client.sources.base import RawSamples
from footfall.client.sources.rotations import make_continuous, quaternion_from_matrix
from footfall.client.tracking import TRACKED_PARTS, TRUTH_PARTS

ALL_PARTS = TRACKED_PARTS + TRUTH_PARTS

DEFAULT_MARKERS: dict[str, tuple[tuple[str, ...], ...]] = {
    "head": (
        ("LFHD", "RFHD", "LBHD", "RBHD"),
        ("Head_FL", "Head_FR", "Head_BL", "Head_BR"),
        ("HEAD",),
    ),
    "left_hand": (("LWRA", "LWRB"), ("LWRI", "LWRO"), ("LWRIST",), ("L_Wrist",)),
    "right_hand": (("RWRA", "RWRB"), ("RWRI", "RWRO"), ("RWRIST",), ("R_Wrist",)),
    "pelvis": (
        ("LASI", "RASI", "LPSI", "RPSI"),
        ("LASI", "RASI", "SACR"),
        ("Hip_FL", "Hip_FR", "Hip_BL", "Hip_BR"),
        ("WAIST",),
    ),
    "left_foot": (("LANK",), ("L_Ankle",)),
    "right_foot": (("RANK",), ("R_Ankle",)),
    "left_toe": (("LTOE",), ("L_Toe",)),
    "right_toe": (("RTOE",), ("R_Toe",)),
}
"""Candidate marker groups per part (the part is their centroid)."""

MARKER_FRAMES: dict[tuple[str, ...], dict[str, tuple[str, ...]]] = {
    ("LFHD", "RFHD", "LBHD", "RBHD"): {
        "left": ("LFHD", "LBHD"),
        "right": ("RFHD", "RBHD"),
        "front": ("LFHD", "RFHD"),
        "back": ("LBHD", "RBHD"),
    },
    ("Head_FL", "Head_FR", "Head_BL", "Head_BR"): {
        "left": ("Head_FL", "Head_BL"),
        "right": ("Head_FR", "Head_BR"),
        "front": ("Head_FL", "Head_FR"),
        "back": ("Head_BL", "Head_BR"),
    },
    ("LASI", "RASI", "LPSI", "RPSI"): {
        "left": ("LASI", "LPSI"),
        "right": ("RASI", "RPSI"),
        "front": ("LASI", "RASI"),
        "back": ("LPSI", "RPSI"),
    },
    ("LASI", "RASI", "SACR"): {
        "left": ("LASI",),
        "right": ("RASI",),
        "front": ("LASI", "RASI"),
        "back": ("SACR",),
    },
    ("Hip_FL", "Hip_FR", "Hip_BL", "Hip_BR"): {
        "left": ("Hip_FL", "Hip_BL"),
        "right": ("Hip_FR", "Hip_BR"),
        "front": ("Hip_FL", "Hip_FR"),
        "back": ("Hip_BL", "Hip_BR"),
    },
}
"""Left/right/front/back markers of the groups that define a segment frame."""

UNITS = {"mm": 0.001, "cm": 0.01, "m": 1.0}
OPTIONS = ("scale", "up", "floor")


def _label(name: str) -> str:
    return name.split(":")[-1].strip().lower()


def write_c3d_markers(
    path: str | Path,
    labels: Sequence[str],
    points: np.ndarray,
    rate_hz: float,
    units: str = "mm",
) -> None:
    """Write marker trajectories to a C3D file.

    Args:
        path: Output file.
        labels: ``M`` marker names.
        points: ``(F, M, 3)`` marker positions in ``units``; NaN where a
            marker is not tracked.
        rate_hz: Frame rate, in Hz.
        units: ``"mm"``, ``"cm"`` or ``"m"``.
    """
    import ezc3d

    data = np.asarray(points, dtype=float)
    if data.ndim != 3 or data.shape[1:] != (len(labels), 3):
        raise ValueError(f"points: expected shape (F, {len(labels)}, 3), got {data.shape}")
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [float(rate_hz)]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    homogeneous = np.ones((4, len(labels), len(data)))
    homogeneous[:3] = np.transpose(data, (2, 1, 0))
    c3d["data"]["points"] = homogeneous
    c3d.add_parameter("POINT", "UNITS", units)
    c3d.write(str(path))


def read_c3d_markers(path: str | Path) -> tuple[list[str], np.ndarray, float, str]:
    """Marker labels, ``(F, M, 3)`` positions (NaN where not tracked), rate and units.

    Raises:
        ValueError: On a missing or unreadable file.
    """
    import ezc3d

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file")
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as error:  # ezc3d raises plain RuntimeError/IOError on bad files
        raise ValueError(f"{path}: cannot read the C3D file ({error})") from None
    point = c3d["parameters"]["POINT"]
    labels = [str(label) for label in point["LABELS"]["value"]]
    data = np.asarray(c3d["data"]["points"], dtype=float)  # (4, M, F)
    positions = np.transpose(data[:3], (2, 1, 0)).copy()
    residuals = c3d["data"]["meta_points"].get("residuals")
    if residuals is not None and np.size(residuals):
        invalid = np.transpose(np.asarray(residuals, dtype=float)[0], (1, 0)) < 0
        if invalid.shape == positions.shape[:2]:
            positions[invalid] = np.nan
    rate = float(np.ravel(point["RATE"]["value"])[0])
    units_value = point.get("UNITS", {}).get("value", ["mm"])
    units = str(units_value[0]).strip().lower() if len(units_value) else "mm"
    return labels, positions, rate, units


def _groups(
    labels: list[str], body_map: Mapping[str, object] | None, source: str
) -> dict[str, tuple[str, ...]]:
    table: dict[str, tuple[tuple[str, ...], ...]] = dict(DEFAULT_MARKERS)
    for part, names in (body_map or {}).items():
        key = "pelvis" if part == "waist" else part
        if key not in ALL_PARTS:
            raise ValueError(f"body_map: expected parts among {', '.join(ALL_PARTS)}, got {part!r}")
        if isinstance(names, str):
            table[key] = ((names,),)
        elif isinstance(names, Sequence) and names and all(isinstance(n, str) for n in names):
            table[key] = (tuple(str(n) for n in names),)
        else:
            raise ValueError(
                f"body_map[{part!r}]: expected a marker name or a list of names, got {names!r}"
            )
    present = {_label(label) for label in labels}
    found: dict[str, tuple[str, ...]] = {}
    for part in ALL_PARTS:
        for group in table[part]:
            if all(name.lower() in present for name in group):
                found[part] = group
                break
    missing = [part for part in TRACKED_PARTS if part not in found]
    if missing:
        raise ValueError(
            f"{source}: no markers for {', '.join(missing)} (tried "
            + "; ".join(f"{p}: " + " | ".join(" ".join(g) for g in table[p]) for p in missing)
            + "); pass body_map={part: marker names}"
        )
    return found


def _frame_from_markers(
    columns: dict[str, np.ndarray], frame: dict[str, tuple[str, ...]]
) -> np.ndarray:
    """Quaternions ``(F, 4)`` of the segment frame defined by marker groups."""

    def mean(names: tuple[str, ...]) -> np.ndarray:
        return np.mean([columns[name.lower()] for name in names], axis=0)

    left = mean(frame["left"]) - mean(frame["right"])
    forward = mean(frame["front"]) - mean(frame["back"])
    with np.errstate(invalid="ignore", divide="ignore"):
        y = left / np.linalg.norm(left, axis=1, keepdims=True)
        x = forward - np.sum(forward * y, axis=1, keepdims=True) * y
        x /= np.linalg.norm(x, axis=1, keepdims=True)
        z = np.cross(x, y)
    matrices = np.stack((x, y, z), axis=2)
    finite = np.isfinite(matrices).all(axis=(1, 2))
    out = np.full((len(matrices), 4), np.nan)
    if finite.any():
        out[finite] = quaternion_from_matrix(matrices[finite])
    return out


def read_c3d_tracking(
    path: str | Path,
    *,
    body_map: Mapping[str, object] | None = None,
    options: Mapping[str, str] | None = None,
) -> RawSamples:
    """Read a C3D marker file as raw tracking samples (Z-up world, metres).

    Args:
        path: The file.
        body_map: Part name to marker name(s), over ``DEFAULT_MARKERS``.
        options: ``scale``, ``up``, ``floor`` (see the module docstring).

    Raises:
        ValueError: On a missing or unreadable file, an unknown option or
            value, or a tracked part without markers.
    """
    options = dict(options or {})
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ValueError(f"C3D option: expected one of {', '.join(OPTIONS)}, got {unknown[0]!r}")
    up = options.get("up", "z").lower()
    if up not in ("y", "z"):
        raise ValueError(f"up: expected 'y' or 'z', got {up!r}")
    floor = options.get("floor", "none").lower()
    if floor not in ("feet", "none"):
        raise ValueError(f"floor: expected 'feet' or 'none', got {floor!r}")
    labels, points, rate, units = read_c3d_markers(path)
    if "scale" in options:
        try:
            scale = float(options["scale"])
        except ValueError:
            raise ValueError(f"scale: expected a number, got {options['scale']!r}") from None
        if not (np.isfinite(scale) and scale > 0):
            raise ValueError(f"scale: expected a number > 0, got {options['scale']!r}")
    elif units in UNITS:
        scale = UNITS[units]
    else:
        raise ValueError(
            f"{path}: POINT:UNITS {units!r} is not one of {', '.join(UNITS)}; pass scale=..."
        )
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"{path}: expected a POINT:RATE > 0, got {rate}")
    if up == "y":
        points = np.stack((points[..., 0], -points[..., 2], points[..., 1]), axis=-1)
    points = points * scale
    groups = _groups(labels, body_map, str(path))
    columns = {_label(label): points[:, k] for k, label in enumerate(labels)}
    frames = len(points)

    def centroid(group: tuple[str, ...]) -> np.ndarray:
        return np.mean([columns[name.lower()] for name in group], axis=0)

    positions = np.stack([centroid(groups[part]) for part in TRACKED_PARTS], axis=1)
    orientations = np.full((frames, len(TRACKED_PARTS), 4), np.nan)
    for p, part in enumerate(TRACKED_PARTS):
        frame = MARKER_FRAMES.get(groups[part])
        if frame is not None:
            orientations[:, p] = _frame_from_markers(columns, frame)
    truth: np.ndarray | None = None
    if any(part in groups for part in TRUTH_PARTS):
        truth = np.full((frames, len(TRUTH_PARTS), 3), np.nan)
        for p, part in enumerate(TRUTH_PARTS):
            if part in groups:
                truth[:, p] = centroid(groups[part])
        if floor == "feet" and np.isfinite(truth[..., 2]).any():
            lowest = float(np.nanmin(truth[..., 2]))
            positions[..., 2] -= lowest
            truth[..., 2] -= lowest
    return RawSamples(
        times=np.arange(frames) / rate,
        positions=positions,
        orientations=make_continuous(orientations),
        truth=truth,
    )
