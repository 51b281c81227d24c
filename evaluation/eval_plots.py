"""Figures of ``footfall eval`` in the manner of the paper's Figures 9-16.

Per experiment:

* ``<name>_zmp.png`` (Figures 9, 10, 13, 15): the measured ZMP along x and y
  with the contact area's lower and upper bounds (x_l, x_u, y_l, y_u of the
  support polygon), one row per method;
* ``<name>_stability.png`` (Figures 11, 12, 14): contact stability over time
  (1 s running fraction and cumulative fraction), one row per method;
* ``<name>_com_height.png`` (Figure 16), for height variations: the CoM height
  with the cps contact stability over time.

And ``contact_stability.png``: contact stability of every experiment and method.
Matplotlib with the non-interactive Agg backend; files only.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from footfall.evaluation.experiments import Experiment
from footfall.evaluation.metrics import Trace, stability_series

COLOURS = {"cps": "tab:blue", "cps-fixed": "tab:orange", "capture-point": "tab:green"}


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
