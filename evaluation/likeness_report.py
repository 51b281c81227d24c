"""Tables of the likeness figures (``footfall.evaluation.likeness``) over an eval's runs.

``footfall eval`` puts the per-run table into ``report.md``; ``footfall eval
--markdown`` prints the short form the README quotes: one row per clip with
recorded feet (cps against the best other method, figure by figure) and the
means over the walking clips, one row per method.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import cast


@dataclass(frozen=True)
class Figure:
    """One likeness figure of a run's metrics and how to read it.

    Attributes:
        key: Key in the run's metrics.
        label: Column title.
        better: ``"high"``, ``"low"`` (smaller magnitude is better) or ``"one"``
            (closest to 1 is better).
        digits: Decimals shown.
        planners_only: Whether only the methods that plan with reachable areas
            have the figure (the ``procedural`` baseline never falls back).
    """

    key: str
    label: str
    better: str
    digits: int = 3
    planners_only: bool = False

    def applies_to(self, method: str) -> bool:
        """Whether ``method`` has this figure."""
        return not (self.planners_only and method == "procedural")


FIGURES: tuple[Figure, ...] = (
    Figure("phase_agreement", "phase agreement", "high"),
    Figure("timing_error_mean_s", "touchdown error s", "low"),
    Figure("timing_error_signed_mean_s", "signed touchdown s", "low"),
    Figure("landing_error_mean_m", "landing error m", "low"),
    Figure("foot_position_error_mean_m", "ankle error m", "low"),
    Figure("cadence_ratio", "cadence ratio", "one", 2),
    Figure("matched_fraction", "steps matched", "high", 2),
    Figure("contact_stability", "contact stability", "high"),
    Figure("whole_body_balance", "own balance", "high"),
    Figure("infeasible_fraction", "fallback", "low", planners_only=True),
)
"""The figures of the tables, in column order."""

SHORT_NAMES = {"cps": "cps", "cps-fixed": "fixed", "capture-point": "cp", "procedural": "proc"}
"""Method names as the short table writes them."""


def _number(metrics: Mapping[str, object], key: str) -> float:
    value = metrics.get(key)
    return float(value) if isinstance(value, int | float) else math.nan


def _cell(value: float, digits: int) -> str:
    return f"{value:.{digits}f}" if math.isfinite(value) else "–"


def score(figure: Figure, value: float) -> float:
    """How good ``value`` is for ``figure``, larger is better (-inf for no value)."""
    if not math.isfinite(value):
        return -math.inf
    if figure.better == "high":
        return value
    if figure.better == "one":
        return -abs(value - 1.0)
    return -abs(value)


def best_method(figure: Figure, runs: Mapping[str, Mapping[str, object]],
                methods: Iterable[str]) -> str | None:
    """The method of ``methods`` with the best value of ``figure`` (None if none has one)."""
    candidates = [
        (score(figure, _number(runs.get(m, {}), figure.key)), m)
        for m in methods
        if figure.applies_to(m)
    ]
    candidates = [(value, method) for value, method in candidates if value > -math.inf]
    return max(candidates)[1] if candidates else None


def with_recorded_feet(results: Iterable[Mapping[str, object]]) -> list[Mapping[str, object]]:
    """The experiments whose runs were compared with recorded feet."""
    chosen = []
    for row in results:
        runs = cast(Mapping[str, Mapping[str, object]], row.get("runs", {}))
        if any(math.isfinite(_number(metrics, "truth_steps")) for metrics in runs.values()):
            chosen.append(row)
    return chosen


def per_run_table(results: Iterable[Mapping[str, object]], methods: Sequence[str]) -> str:
    """Markdown: every run with recorded feet, every figure (the report's likeness section)."""
    lines = [
        "| experiment | method | " + " | ".join(f.label for f in FIGURES)
        + " | recorded feet's stability |",
        "|---|---|" + "---|" * (len(FIGURES) + 1),
    ]
    for row in with_recorded_feet(results):
        runs = cast(Mapping[str, Mapping[str, object]], row["runs"])
        for method in methods:
            if method not in runs:
                continue
            metrics = runs[method]
            cells = [
                _cell(_number(metrics, f.key) if f.applies_to(method) else math.nan, f.digits)
                for f in FIGURES
            ]
            cells.append(_cell(_number(metrics, "truth_contact_stability"), 3))
            lines.append(f"| {row['name']} | {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def method_means(
    results: Iterable[Mapping[str, object]], methods: Sequence[str], kind: str = "walking"
) -> dict[str, dict[str, float]]:
    """Per method, the mean of each figure over the ``kind`` clips with recorded feet.

    Each figure's mean is over the clips where every method it applies to has a
    value (a method that matched no step on a clip has no touchdown error there):
    the methods are compared on the same clips. ``clips`` counts the clips,
    ``clips:KEY`` those behind figure ``KEY``'s mean.
    """
    rows = [row for row in with_recorded_feet(results) if row.get("kind") == kind]
    figures = (*FIGURES, Figure("truth_contact_stability", "", "high"))
    values = {
        (method, figure.key): [
            _number(cast(Mapping[str, Mapping[str, object]], row["runs"]).get(method, {}),
                    figure.key)
            for row in rows
        ]
        for method in methods
        for figure in figures
    }
    means: dict[str, dict[str, float]] = {method: {"clips": float(len(rows))} for method in methods}
    for figure in figures:
        applying = [method for method in methods if figure.applies_to(method)]
        common = [
            index for index in range(len(rows))
            if all(math.isfinite(values[method, figure.key][index]) for method in applying)
        ]
        for method in methods:
            mean = math.nan
            if method in applying and common:
                mean = sum(values[method, figure.key][i] for i in common) / len(common)
            means[method][figure.key] = mean
            means[method]["clips:" + figure.key] = float(len(common))
    return means


def short_table(results: Sequence[Mapping[str, object]], methods: Sequence[str]) -> str:
    """Markdown for the README: cps against the best other method, and the per-method means.

    One row per clip with recorded feet; each cell reads ``cps / best other (method)``.
    Then one row per method with the mean over the walking clips, the best mean in bold.
    """
    others = [method for method in methods if method != "cps"]
    lines: list[str] = []
    if "cps" in methods:
        lines += [
            "| clip | kind | " + " | ".join(f.label for f in FIGURES) + " |",
            "|---|---|" + "---|" * len(FIGURES),
        ]
        for row in with_recorded_feet(results):
            runs = cast(Mapping[str, Mapping[str, object]], row["runs"])
            cells = []
            for figure in FIGURES:
                cps = _cell(_number(runs.get("cps", {}), figure.key), figure.digits)
                best = best_method(figure, runs, others)
                if best is None:
                    cells.append(cps)
                    continue
                value = _cell(_number(runs[best], figure.key), figure.digits)
                cells.append(f"{cps} / {value} {SHORT_NAMES.get(best, best)}")
            lines.append(f"| {row['name']} | {row.get('kind', '')} | " + " | ".join(cells) + " |")
        lines.append("")
    means = method_means(results, methods)
    count = int(next(iter(means.values()))["clips"]) if means else 0
    fewer = [
        f"{figure.label} {int(means[methods[0]]['clips:' + figure.key])}"
        for figure in FIGURES
        if methods and means[methods[0]]["clips:" + figure.key] < count
    ]
    lines += [
        f"Mean over the {count} walking clips with recorded feet"
        + (
            f" (each figure over the clips where every method has it: {', '.join(fewer)})"
            if fewer
            else ""
        )
        + ":",
        "",
        "| method | " + " | ".join(f.label for f in FIGURES) + " |",
        "|---|" + "---|" * len(FIGURES),
    ]
    leaders: dict[str, str] = {
        figure.key: max(methods, key=lambda m: score(figure, means[m][figure.key]))
        for figure in FIGURES
    } if methods else {}
    for method in methods:
        cells = []
        for figure in FIGURES:
            text = _cell(means[method][figure.key], figure.digits)
            if leaders.get(figure.key) == method and text != "–":
                text = f"**{text}**"
            cells.append(text)
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    recorded = next(iter(means.values()), {}).get("truth_contact_stability", math.nan)
    lines += [
        "",
        f"The recorded feet's own contact stability under the same yardstick: "
        f"{_cell(recorded, 3)} (mean of the same clips).",
    ]
    return "\n".join(lines) + "\n"


def fit_table(results: Sequence[Mapping[str, object]], method: str = "cps") -> str:
    """Markdown: each recording's measured body and how close its upper body stays.

    One row per recording (the synthetic experiments and every clip): the body
    it was given (measured by default: height, torso, arm, shoulders, m) and the
    ``method`` run's upper-body error (largest tracker miss per tick; median,
    95th percentile and max, mm).
    """
    lines = [
        "| recording | height m | torso m | arm m | shoulders m | upper body median mm "
        "| p95 mm | max mm |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in results:
        body = cast(Mapping[str, object], row.get("body", {}))
        runs = cast(Mapping[str, Mapping[str, object]], row.get("runs", {}))
        metrics = runs.get(method, {})
        sizes = [_cell(_number(body, key), 3) for key in
                 ("height_m", "torso_length_m", "arm_length_m", "shoulder_width_m")]
        errors = [_cell(1000.0 * _number(metrics, f"upper_body_error_{name}_m"), 1)
                  for name in ("median", "p95", "max")]
        lines.append(f"| {row['name']} | " + " | ".join(sizes + errors) + " |")
    return "\n".join(lines) + "\n"
