from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from footfall.cli import main
from footfall.client.planner_bench import synthetic_walk
from footfall.solver.polygons import contains


def test_synthetic_walk_is_a_plausible_single_support_walk() -> None:
    inputs = synthetic_walk(2.0)
    assert len(inputs) == 200
    heights = np.array([item.com_position[2] - item.support_centre[2] for item in inputs])
    assert np.all((heights > 0.9) & (heights < 1.0))
    speeds = np.array([np.hypot(*item.com_velocity[:2]) for item in inputs])
    np.testing.assert_allclose(speeds, 1.1, atol=0.15)
    sides = np.array([item.swing_side for item in inputs])
    assert set(sides.tolist()) == {-1, 1}
    for item in inputs:
        # the stance sole is beside the CoM path on the side opposite the swing foot
        offset = item.support_centre[:2] - item.com_position[:2]
        left = np.array([-np.sin(item.heading), np.cos(item.heading)])
        assert np.sign(offset @ left) == -item.swing_side
        assert contains(item.support_polygon, item.support_centre[:2])


def test_bench_writes_the_json_figures(tmp_path: Path) -> None:
    out = tmp_path / "planner.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "planner", "--duration", "0.6",
         "--repeat", "1", "--json", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr
    figures = json.loads(out.read_text())
    assert figures["sequence"] == "synthetic-walk"
    assert figures["ticks"] == 60
    assert 0.0 < figures["tick_ms_median"] <= figures["tick_ms_p99"] <= figures["tick_ms_max"]
    total = figures["feasible_fraction"] + figures["captured_fraction"]
    assert abs(total + figures["fallback_fraction"] - 1.0) < 1e-9
    assert "tick_ms_median" in result.stdout


def test_bench_rejects_bad_options(capsys) -> None:
    assert main(["bench", "planner", "--duration", "-1"]) == 2
    assert "--duration must be > 0 s, got -1.0" in capsys.readouterr().err
    assert main(["bench", "planner", "--repeat", "0"]) == 2
    assert "--repeat must be >= 1, got 0" in capsys.readouterr().err


def test_bench_times_a_recorded_clip(shared_data: Path, tmp_path: Path) -> None:
    clip = shared_data / "mocap" / "bandai2_walk_normal.csv"
    out = tmp_path / "clip.json"
    assert main(["bench", "planner", "--clip", str(clip), "--repeat", "1", "--json",
                 str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["sequence"] == "clip:bandai2_walk_normal.csv"
    assert figures["ticks"] > 500


def test_bench_rejects_a_clip_without_feet(tmp_path: Path, capsys) -> None:
    columns = ["t"] + [f"{part}_{axis}" for part in ("head", "left_hand", "right_hand", "pelvis")
                       for axis in "xyz"]
    rows = [[0.01 * k] + [0.0, 0.0, 1.6, 0.2, 0.3, 1.0, 0.2, -0.3, 1.0, 0.0, 0.0, 0.95]
            for k in range(100)]
    clip = tmp_path / "no_feet.csv"
    clip.write_text(",".join(columns) + "\n" + "\n".join(",".join(map(str, row)) for row in rows))
    assert main(["bench", "planner", "--clip", str(clip), "--repeat", "1"]) == 2
    assert "expected left_foot and right_foot columns" in capsys.readouterr().err
