"""The inputs of ``footfall eval``: the paper's experiments and the clips of a data folder.

An ``Experiment`` names one input (a synthetic motion or a tracking file) and
which targets apply to it (walking or standing, SPEC §7 and §10).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

CLIP_SUFFIXES = (".csv", ".bvh", ".c3d")
"""Tracking file kinds ``clip_experiments`` picks up."""


@dataclass(frozen=True)
class Experiment:
    """One input run with every method.

    Attributes:
        name: Short name (file names of the plots).
        title: What it is, for the report.
        spec: Source spec for ``footfall.client.sources.open_source``.
        kind: ``"walking"`` or ``"standing"`` (which targets apply).
        paper: Which of the paper's experiments it stands for, or ``""``.
        height_variation: Whether the CoM height varies (CoM height plot).
    """

    name: str
    title: str
    spec: str
    kind: str
    paper: str = ""
    height_variation: bool = False


def synthetic_experiments(duration_s: float | None = None) -> list[Experiment]:
    """The experiments on the project's own synthetic motions."""
    suffix = "" if duration_s is None else f"?duration={duration_s:g}"
    return [
        Experiment(
            "ideal-double-loop", "ideal double loop (synthetic figure-eight, 1 m/s)",
            f"synthetic:figure8{suffix}", "walking", paper="5.1 ideal double loop",
        ),
        Experiment(
            "double-loop-height", "double loop with CoM height variation of 0.25 m (synthetic)",
            f"synthetic:figure8-height{suffix}", "walking", paper="5.3 height variation",
            height_variation=True,
        ),
        Experiment(
            "straight-walk", "straight walk at 1 m/s (synthetic figure-eight 60 m long, 20 s)",
            "synthetic:figure8?size=60&duration=" + (f"{duration_s:g}" if duration_s else "20"),
            "walking",
        ),
        Experiment(
            "synthetic-standing", "standing at a bench, hand work and reaches (synthetic)",
            f"synthetic:standing{suffix}", "standing",
        ),
        Experiment(
            "synthetic-squat", "squats and pick-ups, 0.40 m deep (synthetic)",
            f"synthetic:squat{suffix}", "standing", height_variation=True,
        ),
    ]


def clip_kind(path: Path) -> tuple[str, str]:
    """(kind, paper experiment) of a clip from its JSON sidecar, else from its name."""
    sidecar = path.with_suffix(".json")
    label = ""
    steps = None
    if sidecar.is_file():
        try:
            info = json.loads(sidecar.read_text())
            label = str(info.get("kind", ""))
            steps = info.get("steps_total")
        except (OSError, ValueError):
            label = ""
    text = f"{label} {path.stem}".lower()
    standing = (label.startswith("b") and not steps) or (steps == 0) or "stand" in path.stem
    kind = "standing" if standing else "walking"
    paper = ""
    if "figure-eight" in text or "figure8" in text:
        paper = "5.1 motion-capture double loop"
    elif kind == "standing":
        paper = "5.2 motion-capture standing"
    return kind, paper


def clip_experiments(data: Path) -> list[Experiment]:
    """Every tracking clip under ``data`` (searched recursively), in name order."""
    clips = sorted(
        path for path in data.rglob("*") if path.suffix.lower() in CLIP_SUFFIXES and path.is_file()
    )
    experiments = []
    for path in clips:
        kind, paper = clip_kind(path)
        experiments.append(
            Experiment(path.stem, f"clip {path.name}", str(path), kind, paper=paper,
                       height_variation=False)
        )
    return experiments
