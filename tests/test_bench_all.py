"""``footfall bench all``: every target's figures collected, held against the goals."""

from __future__ import annotations

import json
import subprocess
import sys

from footfall.bench_all import HEADLINES, headline_rows, machine, markdown


def test_headlines_hold_each_figure_against_its_goal():
    figures = {
        "solver": {"single_us_median": 12.0, "batch256_us_per_problem": 6.0},
        "client": {"tick_ms_median": 0.8},
    }
    rows = {(row["target"], row["what"]): row for row in headline_rows(figures)}
    assert len(rows) == 3  # only the figures that were measured
    single = rows[("solver", "capture problem n = 10, single call, median")]
    assert single["value"] == 12.0 and single["met"] is True
    batched = rows[("solver", "capture problem n = 10, batched 256, per problem")]
    assert batched["met"] is False
    assert rows[("client", "whole client tick, median")]["met"] is True


def test_every_headline_names_a_target_that_exists():
    from footfall.bench import TARGETS

    assert {headline.target for headline in HEADLINES} <= set(TARGETS) - {"all"}


def test_markdown_names_the_machine_the_goals_and_the_failures():
    document = {
        "machine": {**machine(), "cpu": "Test CPU"},
        "load_average_1min_end": 0.5,
        "seconds": 12.0,
        "headlines": headline_rows({"viewer": {"fps": 99.0}}),
        "failed": {"network": "RuntimeError: exit status 2"},
    }
    text = markdown(document)
    assert "Test CPU" in text and "by `footfall bench all`" in text
    row = (
        "| viewer 1280×720, 16 avatars, mesh body, software rendering | 99.0 FPS | ≥ 100 FPS "
        "| **no** |"
    )
    assert row in text
    assert "| `footfall bench network` | failed: RuntimeError: exit status 2 |" in text


def test_bench_all_runs_its_targets_and_writes_every_figure(tmp_path):
    out = tmp_path / "bench.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall", "bench", "all", "--only", "planner", "--markdown",
         "--json", str(out)],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    document = json.loads(out.read_text())
    assert set(document["targets"]) == {"planner"}
    assert document["targets"]["planner"]["ticks"] > 0
    assert document["machine"]["cores"] >= 1
    assert "| per-tick step planning, median |" in result.stdout
    assert result.stdout.startswith("Measured ")


def test_bench_all_refuses_an_unknown_target():
    result = subprocess.run(
        [sys.executable, "-m", "footfall", "bench", "all", "--only", "gpu"],
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 2
    assert "--only: unknown target(s) gpu" in result.stderr
