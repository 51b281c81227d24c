from __future__ import annotations

import math

import numpy as np
import pytest

from footfall.evaluation.result import ReconstructionResult, load_result, result_scenes, save_result
from footfall.state import AvatarState, FootState, Skeleton, StepPlanState


def skeleton(segments: int = 3, joints: int = 5) -> Skeleton:
    return Skeleton(
        segment_names=tuple(f"segment_{k}" for k in range(segments)),
        parents=tuple(range(-1, segments - 1)),
        distal_offsets=np.arange(segments * 3, dtype=float).reshape(segments, 3),
        radii=np.full(segments, 0.04),
        lengths=np.linspace(0.1, 0.5, segments),
        masses=np.full(segments, 2.0),
        joint_names=tuple(f"joint_{k}" for k in range(joints)),
        height_m=1.62,
        mass_kg=55.0,
        colour=(0.1, 0.2, 0.3),
    )


def state(index: int, segments: int = 3, joints: int = 5) -> AvatarState:
    rng = np.random.default_rng(index)
    polygon = rng.normal(size=(4 + index % 3, 2))
    return AvatarState(
        user="ada",
        session_id="abc123",
        sequence=index,
        tracking_time_s=0.01 * index,
        send_time_s=1000.0 + 0.01 * index,
        method="cps",
        root_position=rng.normal(size=3),
        root_orientation=np.array([1.0, 0.0, 0.0, 0.0]),
        joint_angles=rng.normal(size=joints),
        segment_positions=rng.normal(size=(segments, 3)),
        segment_orientations=rng.normal(size=(segments, 4)),
        feet=(
            FootState(rng.normal(size=3), 0.1 * index, True),
            FootState(rng.normal(size=3), -0.2, index % 2 == 0),
        ),
        com_tracked=rng.normal(size=3),
        com_body=rng.normal(size=3),
        zmp=rng.normal(size=3),
        support_polygon=polygon,
        plan=StepPlanState(
            status="feasible" if index % 2 else "captured",
            swing_foot="left" if index % 2 else "",
            landing=rng.normal(size=3),
            duration_s=0.4,
            alpha=0.3,
            omega_i=3.3,
            region_index=index % 4 - 1,
        ),
        metrics={"steps": float(index)} if index else {},
    )


def assert_states_equal(got: AvatarState, expected: AvatarState) -> None:
    for name in ("user", "session_id", "sequence", "tracking_time_s", "send_time_s", "method"):
        assert getattr(got, name) == getattr(expected, name)
    for name in ("root_position", "root_orientation", "joint_angles", "segment_positions",
                 "segment_orientations", "com_tracked", "com_body", "zmp", "support_polygon"):
        assert np.array_equal(getattr(got, name), getattr(expected, name)), name
    for foot, other in zip(got.feet, expected.feet, strict=True):
        assert np.array_equal(foot.position, other.position)
        assert (foot.yaw, foot.in_contact) == (other.yaw, other.in_contact)
    assert got.plan.status == expected.plan.status
    assert got.plan.swing_foot == expected.plan.swing_foot
    assert np.array_equal(got.plan.landing, expected.plan.landing)
    assert (got.plan.duration_s, got.plan.alpha, got.plan.omega_i, got.plan.region_index) == (
        expected.plan.duration_s, expected.plan.alpha, expected.plan.omega_i,
        expected.plan.region_index)


def test_round_trip(tmp_path):
    states = [state(k) for k in range(7)]
    metrics = {"contact_stability": 0.97, "steps": 3.0, "landing_error_mean_m": math.nan}
    path = save_result(tmp_path / "run.npz", skeleton(), states, metrics)
    result = load_result(path)
    assert isinstance(result, ReconstructionResult)
    assert result.skeleton.segment_names == skeleton().segment_names
    assert result.skeleton.parents == (-1, 0, 1)
    assert np.array_equal(result.skeleton.distal_offsets, skeleton().distal_offsets)
    assert result.skeleton.colour == (0.1, 0.2, 0.3)
    assert result.skeleton.height_m == 1.62
    assert len(result.states) == 7
    for got, expected in zip(result.states, states, strict=True):
        assert_states_equal(got, expected)
    assert result.states[3].metrics == {"steps": 3.0}
    assert math.isnan(result.states[0].metrics["steps"])
    assert result.metrics["contact_stability"] == 0.97
    assert math.isnan(result.metrics["landing_error_mean_m"])


def test_round_trip_without_body_segments(tmp_path):
    states = [state(k, segments=0, joints=0) for k in range(3)]
    path = save_result(tmp_path / "empty.npz", skeleton(0, 0), states)
    result = load_result(path)
    assert result.states[1].segment_positions.shape == (0, 3)
    assert result.states[1].joint_angles.shape == (0,)
    assert result.metrics == {}


def test_result_scenes_hold_one_avatar_each(tmp_path):
    path = save_result(tmp_path / "run.npz", skeleton(), [state(k) for k in range(4)])
    scenes = list(result_scenes(path))
    assert [scene.sequence for scene in scenes] == [0, 1, 2, 3]
    assert all(list(scene.avatars) == ["ada"] for scene in scenes)
    assert scenes[2].server_time_s == pytest.approx(1000.02)
    assert scenes[0].skeletons["ada"].segment_names == skeleton().segment_names


def test_bad_files_raise_clear_errors(tmp_path):
    with pytest.raises(ValueError, match=r"^result: no such file .*missing\.npz$"):
        load_result(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"^result: .*junk\.npz is not a readable \.npz file"):
        load_result(junk)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(ValueError, match=r"^result: .*other\.npz is not a Footfall reconstruction"):
        load_result(other)
    with pytest.raises(ValueError, match=r"^states: expected at least one avatar state, got none$"):
        save_result(tmp_path / "none.npz", skeleton(), [])
