from __future__ import annotations

import json
import math

import numpy as np
import pytest

from footfall.client.tracking import FrameFlag
from footfall.evaluation.metrics import (
    Trace,
    compute_metrics,
    foot_penetration,
    foot_skating,
    match_steps,
    runs,
    standing_mask,
    step_events,
    truth_footsteps,
    zmp_inside,
)
from footfall.solver.polygons import convex_hull, sole_polygon

DT = 0.01


def make_trace(
    count: int,
    waist=None,
    feet=None,
    contact=None,
    truth=None,
    statuses=None,
    flags=None,
) -> Trace:
    times = np.arange(count) * DT
    waist = np.tile([0.0, 0.0, 0.9], (count, 1)) if waist is None else waist
    if feet is None:
        feet = np.zeros((count, 2, 3))
        feet[:, 0, 1], feet[:, 1, 1] = 0.08, -0.08
    contact = np.ones((count, 2), dtype=bool) if contact is None else contact
    polygons = []
    for index in range(count):
        corners = [
            sole_polygon(feet[index, foot, :2], 0.0, 0.25, 0.10)
            for foot in (0, 1)
            if contact[index, foot]
        ]
        polygons.append(convex_hull(np.vstack(corners)) if corners else np.zeros((0, 2)))
    return Trace(
        times=times,
        waist_positions=waist,
        feet_positions=feet,
        feet_yaw=np.zeros((count, 2)),
        feet_contact=contact,
        support_polygons=tuple(polygons),
        plan_statuses=np.array(["captured"] * count if statuses is None else statuses, object),
        flags=np.zeros(count, dtype=np.int64) if flags is None else flags,
        truth=np.full((count, 4, 3), np.nan) if truth is None else truth,
        tick_s=np.full(count, 0.0005),
        upper_body_errors=np.full(count, np.nan),
    )


def walking_feet(count: int, step_every: int = 60, swing: int = 30, length: float = 0.5):
    """Feet that alternate steps of `length` along x; returns positions and contacts."""
    feet = np.zeros((count, 2, 3))
    feet[:, 0, 1], feet[:, 1, 1] = 0.08, -0.08
    contact = np.ones((count, 2), dtype=bool)
    x = [0.0, 0.0]
    for start in range(10, count - swing - 1, step_every):
        foot = (start // step_every) % 2
        for k in range(swing):
            feet[start + k, foot, 0] = x[foot] + length * (k + 1) / swing
            feet[start + k, foot, 2] = 0.1 * math.sin(math.pi * (k + 1) / swing)
            contact[start + k, foot] = False
        x[foot] += length
        feet[start + swing :, foot, 0] = x[foot]
    return feet, contact


def test_runs():
    assert runs(np.array([0, 1, 1, 0, 1], dtype=bool)) == [(1, 3), (4, 5)]
    assert runs(np.zeros(3, dtype=bool)) == []


def test_step_events_period_and_length():
    feet, contact = walking_feet(400)
    trace = make_trace(400, feet=feet, contact=contact)
    events = step_events(trace)
    assert len(events) == 6
    assert [event.foot for event in events] == [0, 1, 0, 1, 0, 1]
    assert all(event.travel_m == pytest.approx(0.5) for event in events)
    # a step-to gait: the left foot lands 0.5 m ahead of the right, the right beside it
    assert events[0].length_m == pytest.approx(math.hypot(0.5, 0.16))
    assert events[1].length_m == pytest.approx(0.16)
    metrics = compute_metrics(trace)
    assert metrics["steps"] == 6
    assert metrics["step_period_mean_s"] == pytest.approx(0.6)
    assert metrics["step_duration_mean_s"] == pytest.approx(0.31)
    assert metrics["foot_skating_m"] == 0.0


def test_foot_skating_is_the_mean_slide_per_stance():
    feet, contact = walking_feet(400)
    feet[:, 1, 0] += np.linspace(0.0, 0.04, 400)  # the right foot slides 4 cm over the run
    trace = make_trace(400, feet=feet, contact=contact)
    stances = len(runs(contact[:, 0])) + len(runs(contact[:, 1]))
    right_slide = sum(
        0.04 / 399 * (stop - start - 1) for start, stop in runs(contact[:, 1])
    )
    assert foot_skating(trace) == pytest.approx(right_slide / stances)


def test_foot_penetration():
    feet, contact = walking_feet(200)
    feet[50, 0, 2] = -0.012
    assert foot_penetration(make_trace(200, feet=feet, contact=contact)) == pytest.approx(0.012)
    assert foot_penetration(make_trace(200)) == 0.0


def test_contact_stability_and_infeasible_fraction():
    statuses = ["captured"] * 150 + ["fallback"] * 50
    assert compute_metrics(make_trace(200, statuses=statuses))["contact_stability"] == 1.0
    metrics = compute_metrics(make_trace(200, statuses=statuses))
    assert metrics["infeasible_fraction"] == 0.25
    contact = np.ones((200, 2), dtype=bool)
    contact[100:] = False
    trace = make_trace(200, contact=contact)
    assert compute_metrics(trace)["contact_stability"] == pytest.approx(0.5)
    # no foot down for half the run: no placement could do better
    assert compute_metrics(trace)["contact_stability_ceiling"] == pytest.approx(0.5)
    zmp = np.zeros((200, 2))
    assert zmp_inside(zmp, trace.support_polygons).sum() == 100


def test_lost_frames_do_not_count_toward_contact_stability():
    contact = np.ones((200, 2), dtype=bool)
    contact[100:] = False
    flags = np.zeros(200, dtype=np.int64)
    flags[100:] = FrameFlag.LOST
    metrics = compute_metrics(make_trace(200, contact=contact, flags=flags))
    assert metrics["contact_stability"] == 1.0
    assert metrics["contact_stability_ceiling"] == 1.0
    assert metrics["bad_frames"] == 100


def test_spurious_steps_while_the_operator_stands():
    feet, contact = walking_feet(1700, step_every=400)
    trace = make_trace(1700, feet=feet, contact=contact)  # the waist never moves
    assert standing_mask(trace).all()
    metrics = compute_metrics(trace)
    assert metrics["standing_s"] == pytest.approx(17.0)
    assert metrics["spurious_steps"] == 5
    assert metrics["spurious_steps_per_17s"] == pytest.approx(5.0)


def test_no_spurious_step_rate_from_a_moment_of_standing():
    feet, contact = walking_feet(200, step_every=100)
    metrics = compute_metrics(make_trace(200, feet=feet, contact=contact))
    assert metrics["standing_s"] == pytest.approx(2.0)
    assert metrics["spurious_steps"] == 2
    assert math.isnan(metrics["spurious_steps_per_17s"])


def test_walking_waist_is_not_standing():
    waist = np.tile([0.0, 0.0, 0.9], (600, 1))
    waist[:, 0] = np.arange(600) * DT * 1.0
    mask = standing_mask(make_trace(600, waist=waist))
    assert not mask.any()


def truth_walk(count: int, step_every: int = 60, length: float = 0.5):
    """Recorded ankles and toes of alternating steps along x (toe 0.15 m ahead)."""
    feet, _ = walking_feet(count, step_every=step_every, swing=30, length=length)
    truth = np.zeros((count, 4, 3))
    truth[:, 0:2] = feet
    truth[:, 2:4] = feet + np.array([0.15, 0.0, 0.0])
    return truth


def test_truth_footsteps_follow_the_readme_rules():
    truth = truth_walk(400)
    steps = truth_footsteps(np.arange(400) * DT, truth)
    assert len(steps) == 6
    assert [step.foot for step in steps] == [0, 1, 0, 1, 0, 1]
    assert steps[0].position == pytest.approx([0.5 + 0.075, 0.08], abs=1e-9)
    # an in-place shift of 5 cm is not a step
    short = truth_walk(400, length=0.05)
    assert truth_footsteps(np.arange(400) * DT, short) == []


def test_truth_comparison_metrics():
    truth = truth_walk(400)
    feet, contact = walking_feet(400)
    waist = np.tile([0.0, 0.0, 0.9], (400, 1))
    waist[:, 0] = np.linspace(0.0, 1.5, 400)
    trace = make_trace(400, waist=waist, feet=feet, contact=contact, truth=truth)
    metrics = compute_metrics(trace)
    assert metrics["truth_steps"] == 6
    assert metrics["step_count_ratio"] == pytest.approx(1.0)
    assert metrics["matched_steps"] == 6
    # avatar soles land on the ankle positions, the truth foot is the ankle-toe middle
    assert metrics["landing_error_mean_m"] == pytest.approx(0.075, abs=1e-9)
    assert metrics["timing_error_mean_s"] < 0.1
    assert 0.0 <= metrics["truth_contact_stability"] <= 1.0
    # no placement beats its ceiling: the avatar's soles, and the recorded ones
    assert metrics["contact_stability"] <= metrics["contact_stability_ceiling"] <= 1.0
    assert (metrics["truth_contact_stability"] <= metrics["truth_contact_stability_ceiling"]
            <= 1.0)
    pairs = match_steps(step_events(trace), truth_footsteps(trace.times, truth))
    assert all(event.foot == step.foot for event, step in pairs)


def test_metrics_are_json_ready_and_named():
    metrics = compute_metrics(make_trace(50))
    for key in ("frames", "duration_s", "contact_stability", "steps", "step_period_mean_s",
                "infeasible_fraction", "foot_skating_m", "bad_frames", "tick_ms_median",
                "tick_ms_p99", "upper_body_error_max_m", "contact_stability_ceiling"):
        assert key in metrics
    assert metrics["tick_ms_median"] == pytest.approx(0.5)
    json.dumps(metrics)


def test_trace_validation():
    trace = make_trace(10)
    with pytest.raises(ValueError, match=r"^feet_yaw: expected shape \(10, 2\), got \(9, 2\)$"):
        Trace(**{**trace.__dict__, "feet_yaw": np.zeros((9, 2))})
    with pytest.raises(ValueError, match=r"^support_polygons: expected 10 polygons, got 3$"):
        Trace(**{**trace.__dict__, "support_polygons": trace.support_polygons[:3]})
    with pytest.raises(ValueError, match=r"^sole: expected a positive length and width"):
        Trace(**{**trace.__dict__, "sole_width_m": 0.0})


WALKING_CLIPS = (
    "pymo_figure8_walk",
    "bandai2_walk_normal",
    "bandai2_walk_elderly",
    "bandai2_walk_turn_left",
    "bandai2_walk_turn_right",
    "mct_walk2_markers",
    "cmu13_10_reach_tiptoe_daz",
)


@pytest.mark.parametrize("clip", WALKING_CLIPS)
def test_truth_footsteps_reproduce_the_readme_counts(shared_data, clip):
    from footfall.client.sources.csv import read_tracking_csv

    path = shared_data / "mocap" / f"{clip}.csv"
    if not path.is_file():
        pytest.skip(f"{path} not present")
    info = json.loads(path.with_suffix(".json").read_text())
    raw = read_tracking_csv(path)
    steps = truth_footsteps(raw.times, raw.truth)
    assert len(steps) == info["steps_total"]


def test_body_com_offsets_compare_the_segment_mass_com_with_the_tracked_waist():
    trace = make_trace(100)
    assert "com_body_horizontal_rms_m" not in compute_metrics(trace)  # no body CoM known
    body = trace.waist_positions + np.array([0.03, 0.04, 0.05])
    body[7] = np.nan  # a tick without a body is left out
    with_body = Trace(**{**trace.__dict__, "body_com_positions": body})
    metrics = compute_metrics(with_body)
    assert metrics["com_body_vertical_mean_m"] == pytest.approx(0.05)
    assert metrics["com_body_horizontal_rms_m"] == pytest.approx(0.05)
    with pytest.raises(ValueError) as raised:
        Trace(**{**trace.__dict__, "body_com_positions": body[:5]})
    assert str(raised.value) == "body_com_positions: expected shape (100, 3), got (5, 3)"


def test_a_foot_held_up_for_seconds_before_its_step_is_not_standing():
    """The operator stands on one foot while the other is up: not standing still.

    A dancer circles a foot in the air for 2.5 s before setting it down 0.3 m
    away; the mask once took every swing to last at most a second, and
    counted the first 1.5 s of that one as standing.
    """
    count = 700
    truth = np.zeros((count, 4, 3))
    truth[:, 0, 1], truth[:, 1, 1] = 0.08, -0.08
    lift, land = 100, 350  # the right foot is up from 1.0 s to 3.5 s
    for index in range(lift, land):
        share = (index - lift + 1) / (land - lift)
        turn = 4.0 * math.pi * share  # two circles of 0.15 m radius: 0.75 m/s
        truth[index, 1, 0] = 0.3 * share + 0.15 * math.sin(turn)
        truth[index, 1, 1] = -0.08 - 0.15 * (1.0 - math.cos(turn))
        truth[index, 1, 2] = 0.1 * math.sin(math.pi * share)
    truth[land:, 1, 0] = 0.3
    truth[:, 2:4] = truth[:, 0:2] + np.array([0.15, 0.0, 0.0])
    trace = make_trace(count, truth=truth)
    steps = truth_footsteps(trace.times, truth)
    assert len(steps) == 1
    assert steps[0].lift_time_s == pytest.approx(lift * DT, abs=0.05)  # 50 ms smoothing
    mask = standing_mask(trace)
    up = (trace.times > lift * DT) & (trace.times < land * DT)
    assert not mask[up].any()
    # still before the lift (beyond the window) and after the landing's window
    assert mask[trace.times < lift * DT - 0.6].all()
    assert mask[trace.times > land * DT + 0.6].all()
