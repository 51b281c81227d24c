"""open_source / load_recording dispatch (footfall.client.sources)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from footfall.client.sources import SYNTHETIC_MOTIONS, FrameSource, load_recording, open_source
from footfall.client.sources.csv import write_tracking_csv


def test_synthetic_names_and_prefixed_specs() -> None:
    assert SYNTHETIC_MOTIONS == ("figure8", "standing", "figure8-height", "squat")
    plain = load_recording("figure8")
    prefixed = load_recording("synthetic:figure8")
    np.testing.assert_array_equal(plain.positions, prefixed.positions)
    short = load_recording("synthetic:figure8?duration=2&speed=1.2", rate_hz=50.0)
    assert len(short.times) == 101
    np.testing.assert_allclose(np.diff(short.times), 0.02)


def test_sources_satisfy_the_protocol(tmp_path: Path) -> None:
    path = tmp_path / "a.csv"
    write_tracking_csv(path, np.arange(3) / 10, np.ones((3, 4, 3)))
    for spec in ("standing", str(path)):
        source = open_source(spec)
        assert isinstance(source, FrameSource)
        assert source.rate_hz == 100.0
        frames = list(source.frames())
        assert len(frames) == source.stats["frames"]
        source.close()


def test_seed_changes_standing_and_is_deterministic() -> None:
    a = load_recording("standing", seed=1)
    b = load_recording("standing", seed=1)
    c = load_recording("standing", seed=2)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert not np.allclose(a.positions, c.positions)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("", "spec: expected a .csv, .bvh or .c3d file, a synthetic motion (figure8, standing"),
        ("walk.txt", "spec: expected a .csv, .bvh or .c3d file"),
        (
            "synthetic:jog",
            "motion: expected one of figure8, standing, figure8-height, squat, got 'jog'",
        ),
        ("figure8?pace=3", "synthetic option: expected one of duration, speed, size, height"),
        ("figure8?speed=fast", "synthetic option speed: expected a number, got 'fast'"),
        ("figure8?speed=9", "speed_mps: expected a number in [0.0, 5.0], got 9.0"),
        ("figure8?speed", "spec: expected key=value options after '?'"),
        ("missing.csv", "missing.csv: no such file"),
    ],
)
def test_bad_specs_have_clear_messages(spec: str, message: str) -> None:
    with pytest.raises(ValueError) as error:
        open_source(spec)
    assert message in str(error.value)


def test_rate_and_body_map_are_validated(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"rate_hz: expected a number in \[1, 10000\], got 0"):
        open_source("figure8", rate_hz=0)
    path = tmp_path / "a.csv"
    write_tracking_csv(path, np.arange(3) / 10, np.ones((3, 4, 3)))
    with pytest.raises(ValueError, match="body_map: not used by csv sources"):
        open_source(str(path), body_map={"head": "Head"})


def test_synthetic_walks_carry_their_ground_truth_feet_through_open_source():
    walk = load_recording("synthetic:figure8?duration=6")
    assert walk.has_truth
    assert np.isfinite(walk.truth[:, :2]).all()
    assert not load_recording("synthetic:standing?duration=3").has_truth
