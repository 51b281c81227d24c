"""Figures of ``footfall eval`` in the manner of the paper's Figures 9-16.

Per experiment:

* ``<name>_zmp.png`` (Figures 9, 10, 13, 15): the measured ZMP along x and y
  with the contact area's lower and upper bounds (x_l, x_u, y_l, y_u of the
  support polygon), one row per method;
* ``<name>_stability.png`` (Figures 11, 12, 14): contact stability over time
  (1 s running fraction and cumulative fraction), one row per method;
* ``<name>_com_height.png`` (Figure 16), for height variations: the CoM height
  with the cps contact stability over time;
* ``<name>_footsteps.png``, for runs with recorded feet: every method's
  landings against the recorded footsteps, from above and as a gait diagram.

And ``contact_stability.png``: contact stability of every experiment and method;
``likeness.png``: the likeness figures per method over the clips with recorded feet.
Matplotlib with the non-interactive Agg backend; files only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from footfall.evaluation.experiments import Experiment
from footfall.evaluation.metrics import Trace, stability_series

COLOURS = {
    "cps": "tab:blue", "cps-fixed": "tab:orange", "capture-point": "tab:green",
    "procedural": "tab:purple",
}


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _bounds(polygons: Sequence[np.ndarray], axis: int) -> tuple[np.ndarray, np.ndarray]:
    lower = np.full(len(polygons), np.nan)
    upper = np.full(len(polygons), np.nan)
    for index, polygon in enumerate(polygons):
        if len(polygon):
            lower[index] = float(np.min(polygon[:, axis]))
            upper[index] = float(np.max(polygon[:, axis]))
    return lower, upper


def running_fraction(inside: np.ndarray, times: np.ndarray, window_s: float = 1.0) -> np.ndarray:
    """Fraction of ticks inside over the trailing ``window_s`` at every tick."""
    cumulative = np.concatenate(([0.0], np.cumsum(inside.astype(float))))
    start = np.searchsorted(times, times - window_s, side="left")
    stop = np.arange(1, len(times) + 1)
    return (cumulative[stop] - cumulative[start]) / np.maximum(stop - start, 1)


def plot_experiment(out: Path, experiment: Experiment, traces: dict[str, Trace]) -> list[Path]:
    """Write the figures of one experiment; returns the files written."""
    plt = _pyplot()
    methods = list(traces)
    series = {method: stability_series(trace) for method, trace in traces.items()}
    written: list[Path] = []

    figure, axes = plt.subplots(
        len(methods), 2, figsize=(13, 2.6 * len(methods)), squeeze=False, sharex=True
    )
    for row, method in enumerate(methods):
        trace = traces[method]
        zmp, _ = series[method]
        for column, axis_name in enumerate("xy"):
            axis = axes[row][column]
            lower, upper = _bounds(trace.support_polygons, column)
            axis.fill_between(trace.times, lower, upper, color="0.85", step="post",
                              label=f"contact area {axis_name}_l..{axis_name}_u")
            axis.plot(trace.times, lower, color="0.4", linewidth=0.6)
            axis.plot(trace.times, upper, color="0.4", linewidth=0.6)
            axis.plot(trace.times, zmp[:, column], color=COLOURS.get(method, "k"),
                      linewidth=0.9, label=f"ZMP r_{axis_name}")
            axis.set_ylabel(f"{method}\n{axis_name} (m)")
            if row == 0:
                axis.set_title(f"{experiment.name}: ZMP and contact area along {axis_name}")
                axis.legend(loc="upper right", fontsize=7)
    for axis in axes[-1]:
        axis.set_xlabel("time (s)")
    figure.tight_layout()
    path = out / f"{experiment.name}_zmp.png"
    figure.savefig(path, dpi=90)
    plt.close(figure)
    written.append(path)

    figure, axes = plt.subplots(
        len(methods), 1, figsize=(11, 2.0 * len(methods)), squeeze=False, sharex=True
    )
    for row, method in enumerate(methods):
        trace = traces[method]
        _, inside = series[method]
        axis = axes[row][0]
        cumulative = np.cumsum(inside) / np.arange(1, len(inside) + 1)
        axis.plot(trace.times, 100 * running_fraction(inside, trace.times),
                  color=COLOURS.get(method, "k"), linewidth=0.9, label="1 s window")
        axis.plot(trace.times, 100 * cumulative, color="k", linewidth=0.8, linestyle="--",
                  label=f"cumulative ({100 * float(np.mean(inside)):.1f} %)")
        axis.set_ylim(-5, 105)
        axis.set_ylabel(f"{method}\nstable (%)")
        axis.legend(loc="lower right", fontsize=7)
    axes[0][0].set_title(f"{experiment.name}: contact stability over time")
    axes[-1][0].set_xlabel("time (s)")
    figure.tight_layout()
    path = out / f"{experiment.name}_stability.png"
    figure.savefig(path, dpi=90)
    plt.close(figure)
    written.append(path)

    if experiment.height_variation:
        shown = "cps" if "cps" in traces else methods[0]
        trace = traces[shown]
        _, inside = series[shown]
        figure, axis = plt.subplots(figsize=(11, 3.2))
        axis.plot(trace.times, trace.waist_positions[:, 2] - trace.ground_z, color="tab:red",
                  label="CoM (waist) height")
        axis.set_ylabel("CoM height (m)")
        axis.set_xlabel("time (s)")
        twin = axis.twinx()
        twin.plot(trace.times, 100 * running_fraction(inside, trace.times), color="tab:blue",
                  linewidth=0.8, label=f"{shown} contact stability, 1 s window")
        twin.set_ylabel("stable (%)")
        twin.set_ylim(-5, 105)
        axis.set_title(f"{experiment.name}: CoM height and contact stability ({shown})")
        figure.legend(loc="lower left", fontsize=7)
        figure.tight_layout()
        path = out / f"{experiment.name}_com_height.png"
        figure.savefig(path, dpi=90)
        plt.close(figure)
        written.append(path)
    return written


def plot_summary(out: Path, results: Sequence[dict[str, object]], methods: Sequence[str]) -> Path:
    """Grouped bars of contact stability per experiment and method, each with its ceiling.

    The ceiling (``footfall.evaluation.ceiling``) marks the most any placement of the soles
    could score with that run's step timing.
    """
    plt = _pyplot()
    names = [str(row["name"]) for row in results]
    figure, axis = plt.subplots(figsize=(max(8.0, 0.7 * len(names) + 3), 4.5))
    width = 0.8 / max(len(methods), 1)
    positions = np.arange(len(names))
    for index, method in enumerate(methods):
        values: list[float] = []
        ceilings: list[float] = []
        for row in results:
            runs = row["runs"]
            metrics = runs.get(method, {}) if isinstance(runs, dict) else {}
            for key, into in (("contact_stability", values),
                              ("contact_stability_ceiling", ceilings)):
                value = metrics.get(key) if isinstance(metrics, dict) else None
                into.append(float(value) if isinstance(value, (int, float)) else np.nan)
        centres = positions + (index - (len(methods) - 1) / 2) * width
        axis.bar(centres, values, width, label=method, color=COLOURS.get(method))
        axis.scatter(centres, ceilings, marker="_", s=60, color="k", linewidths=1.2,
                     label="ceiling of the run's step timing" if index == 0 else None, zorder=3)
    axis.axhline(0.95, color="k", linestyle="--", linewidth=0.8, label="walking target 0.95")
    axis.axhline(0.98, color="k", linestyle=":", linewidth=0.8, label="standing target 0.98")
    axis.set_xticks(positions)
    axis.set_xticklabels(names, rotation=60, ha="right", fontsize=8)
    axis.set_ylim(0, 1.05)
    axis.set_ylabel("contact stability")
    axis.set_title("Contact stability per experiment and method")
    axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    figure.tight_layout()
    path = out / "contact_stability.png"
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


HEIGHT_VARIATION_M = 0.05
"""Range of the waist height (5th to 95th percentile) above which a run gets a CoM height plot."""


def plot_run(out: Path, name: str, spec: str, method: str, trace: Trace) -> list[Path]:
    """Draw one run's figures into ``out`` (created), named after ``name``; the files."""
    heights = trace.waist_positions[:, 2]
    heights = heights[np.isfinite(heights)]
    spread = float(np.ptp(np.percentile(heights, [5, 95]))) if heights.size else 0.0
    varies = spread > HEIGHT_VARIATION_M
    experiment = Experiment(name, spec, spec, "walking", height_variation=varies)
    out.mkdir(parents=True, exist_ok=True)
    return plot_experiment(out, experiment, {method: trace})


def _along_path(times: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Cumulative horizontal distance travelled along ``path`` ``(T, 2)``, in m (NaN-safe)."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    steps[~np.isfinite(steps)] = 0.0
    return np.concatenate(([0.0], np.cumsum(steps)))


def plot_footsteps(out: Path, experiment: Experiment, traces: dict[str, Trace]) -> list[Path]:
    """Footsteps of every method against the recorded ones, for a run with recorded feet.

    ``<name>_footsteps.png``: left, the top view (landings of each method, the
    recorded footsteps in black, the waist path in grey); right, a gait
    diagram: each landing's position along the walk (the distance the waist
    has travelled at the waist point nearest the landing) against its time,
    left feet as circles, right feet as crosses. Nothing is written (and an
    empty list returned) when the run has no recorded feet.
    """
    from footfall.evaluation.metrics import step_events, truth_footsteps

    methods = [method for method, trace in traces.items() if trace.has_truth]
    if not methods:
        return []
    plt = _pyplot()
    reference = traces[methods[0]]
    waist = reference.waist_positions[:, :2]
    along = _along_path(reference.times, waist)
    recorded = truth_footsteps(reference.times, reference.truth)

    def position_along(point: np.ndarray) -> float:
        nearest = int(np.nanargmin(np.linalg.norm(waist - point[:2], axis=1)))
        return float(along[nearest])

    figure, (top, gait) = plt.subplots(1, 2, figsize=(14, 5.5))
    top.plot(waist[:, 0], waist[:, 1], color="0.75", linewidth=1.0, label="waist")
    for foot, marker in ((0, "o"), (1, "x")):
        steps = [step for step in recorded if step.foot == foot]
        if steps:
            points = np.array([step.position for step in steps])
            label = "recorded" if foot == 0 else None
            top.scatter(points[:, 0], points[:, 1], marker=marker, color="k", s=36,
                        label=label, zorder=4)
            gait.scatter([step.start_time_s for step in steps],
                         [position_along(step.position) for step in steps],
                         marker=marker, color="k", s=36, label=label, zorder=4)
    for method in methods:
        events = step_events(traces[method])
        colour = COLOURS.get(method, "k")
        for foot, marker in ((0, "o"), (1, "x")):
            chosen = [event for event in events if event.foot == foot]
            if not chosen:
                continue
            points = np.array([event.land_position[:2] for event in chosen])
            label = method if foot == 0 else None
            top.scatter(points[:, 0], points[:, 1], marker=marker, color=colour, s=18,
                        alpha=0.8, label=label)
            gait.scatter([event.land_time_s for event in chosen],
                         [position_along(point) for point in points], marker=marker,
                         color=colour, s=18, alpha=0.8, label=label)
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m, not to the scale of x)")
    top.set_title(f"{experiment.name}: footsteps from above (o left, x right)")
    if top.get_legend_handles_labels()[0]:
        top.legend(fontsize=7, loc="best")
    gait.set_xlabel("landing time (s)")
    gait.set_ylabel("position along the walk (m)")
    gait.set_title("gait diagram: where along the walk each foot lands, and when")
    if gait.get_legend_handles_labels()[0]:
        gait.legend(fontsize=7, loc="upper left")
    figure.tight_layout()
    path = out / f"{experiment.name}_footsteps.png"
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return [path]


def plot_likeness_summary(
    out: Path, results: Sequence[dict[str, object]], methods: Sequence[str]
) -> Path | None:
    """``likeness.png``: each likeness figure per method, one dot per clip with recorded feet.

    One panel per figure of ``footfall.evaluation.likeness_report.FIGURES``; the
    bar is the mean over the walking clips, the dots the clips themselves.
    Returns ``None`` (nothing written) when no clip has recorded feet.
    """
    from footfall.evaluation.likeness_report import FIGURES, method_means, with_recorded_feet

    rows = with_recorded_feet(results)
    if not rows:
        return None
    plt = _pyplot()
    means = method_means(rows, methods)
    columns = 5
    panels = len(FIGURES)
    figure, axes = plt.subplots(
        (panels + columns - 1) // columns, columns, figsize=(16, 6.5), squeeze=False
    )
    for index, figure_spec in enumerate(FIGURES):
        axis = axes[index // columns][index % columns]
        for position, method in enumerate(methods):
            if not figure_spec.applies_to(method):
                continue
            colour = COLOURS.get(method, "k")
            axis.bar(position, means[method][figure_spec.key], color=colour, alpha=0.45)
            values = []
            for row in rows:
                runs = row["runs"]
                metrics = runs.get(method, {}) if isinstance(runs, dict) else {}
                value = metrics.get(figure_spec.key) if isinstance(metrics, dict) else None
                if isinstance(value, (int, float)) and np.isfinite(value):
                    values.append(float(value))
            jitter = np.linspace(-0.2, 0.2, len(values))
            axis.scatter(position + jitter, values, color=colour, s=10, zorder=3)
        axis.set_xticks(range(len(methods)))
        axis.set_xticklabels(methods, rotation=30, ha="right", fontsize=7)
        better = {"high": "higher is better", "low": "nearer 0 is better",
                  "one": "nearer 1 is better"}[figure_spec.better]
        axis.set_title(f"{figure_spec.label}\n({better})", fontsize=9)
        if figure_spec.better == "one":
            axis.axhline(1.0, color="k", linewidth=0.6, linestyle="--")
        if figure_spec.key == "timing_error_signed_mean_s":
            axis.axhline(0.0, color="k", linewidth=0.6)
    for index in range(panels, axes.size):
        axes[index // columns][index % columns].axis("off")
    figure.suptitle("Likeness to the recorded feet: bars the mean over walking clips, "
                    "dots every clip with recorded feet")
    figure.tight_layout()
    path = out / "likeness.png"
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path
