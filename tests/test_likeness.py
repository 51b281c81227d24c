"""Likeness to the recorded feet, on constructed cases whose answers are known."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from footfall.evaluation.likeness import (
    cadence,
    foot_position_error,
    phase_agreement,
    touchdown_errors,
    whole_body_balance,
)
from footfall.evaluation.metrics import Trace, compute_metrics, truth_foot_flat
from footfall.solver.polygons import convex_hull, sole_polygon

DT = 0.01
CYCLE = 100  # ticks of one gait cycle (1 s): 65 on the ground, 35 in the air per foot
SWING = 35
STRIDE = 1.2  # m a foot travels per swing


def recorded_walk(cycles: int = 5) -> np.ndarray:
    """``(T, 4, 3)`` ankles and toes of a walker: flat stances, constant-speed swings.

    The right foot swings half a cycle after the left; a swing moves the foot
    ``STRIDE`` forward at constant speed and stops dead (a foot-flat from the
    next sample on).
    """
    count = cycles * CYCLE + 60
    truth = np.zeros((count, 4, 3))
    for foot, offset, y in ((0, 20, 0.1), (1, 20 + CYCLE // 2, -0.1)):
        x = np.zeros(count)
        position = 0.0 if foot == 0 else STRIDE / 2
        for tick in range(count):
            phase = (tick - offset) % CYCLE
            if tick >= offset and phase < SWING:
                position += STRIDE / SWING
            x[tick] = position
        truth[:, foot, 0], truth[:, foot, 1] = x, y
        truth[:, foot + 2, 0], truth[:, foot + 2, 1] = x + 0.15, y
        truth[:, foot + 2, 2] = 0.0
        truth[:, foot, 2] = 0.08
    return truth


def trace_with_feet(truth: np.ndarray, contact: np.ndarray, soles: np.ndarray,
                    ankles: np.ndarray, com: np.ndarray | None = None) -> Trace:
    count = len(truth)
    times = np.arange(count) * DT
    polygons = []
    for index in range(count):
        corners = [sole_polygon(soles[index, foot, :2], 0.0, 0.25, 0.10)
                   for foot in (0, 1) if contact[index, foot]]
        polygons.append(convex_hull(np.vstack(corners)) if corners else np.zeros((0, 2)))
    speed = STRIDE / (CYCLE * DT)  # the walker's mean speed, m/s
    waist = np.column_stack([speed * times, np.zeros(count), np.full(count, 0.9)])
    return Trace(
        times=times,
        waist_positions=waist,
        feet_positions=soles,
        feet_yaw=np.zeros((count, 2)),
        feet_contact=contact,
        support_polygons=tuple(polygons),
        plan_statuses=np.array(["feasible"] * count, dtype=object),
        flags=np.zeros(count, dtype=np.int64),
        truth=truth,
        tick_s=np.full(count, 0.0005),
        upper_body_errors=np.zeros(count),
        body_com_positions=com,
        ankle_positions=ankles,
    )


def avatar_as_recorded(delay_ticks: int = 0) -> Trace:
    """An avatar whose feet are the recorded feet, ``delay_ticks`` late."""
    truth = recorded_walk()
    probe = trace_with_feet(truth, np.ones((len(truth), 2), bool),
                            np.zeros((len(truth), 2, 3)), truth[:, :2].copy())
    flat = truth_foot_flat(probe)
    soles = np.zeros((len(truth), 2, 3))
    soles[:, :, :2] = 0.5 * (truth[:, :2, :2] + truth[:, 2:, :2])
    ankles = truth[:, :2].copy()
    if delay_ticks:
        def late(array: np.ndarray) -> np.ndarray:
            shifted = np.roll(array, delay_ticks, axis=0)
            shifted[:delay_ticks] = array[0]
            return shifted

        flat, soles, ankles = late(flat), late(soles), late(ankles)
    return trace_with_feet(truth, flat, soles, ankles)


def test_the_recorded_feet_themselves_score_full_likeness():
    metrics = compute_metrics(avatar_as_recorded())
    assert metrics["truth_steps"] >= 8
    assert metrics["matched_fraction"] == 1.0
    assert metrics["phase_agreement"] == 1.0
    assert metrics["timing_error_mean_s"] == pytest.approx(0.0, abs=1e-9)
    assert metrics["timing_error_signed_mean_s"] == pytest.approx(0.0, abs=1e-9)
    assert metrics["landing_error_mean_m"] == pytest.approx(0.0, abs=1e-9)
    assert metrics["foot_position_error_mean_m"] == pytest.approx(0.0, abs=1e-12)
    assert metrics["cadence_ratio"] == pytest.approx(1.0)


def test_the_same_feet_a_tenth_of_a_second_late():
    metrics = compute_metrics(avatar_as_recorded(delay_ticks=10))
    assert metrics["matched_fraction"] == 1.0
    assert metrics["timing_error_mean_s"] == pytest.approx(0.1, abs=1e-9)
    assert metrics["timing_error_signed_mean_s"] == pytest.approx(0.1, abs=1e-9)
    assert metrics["landing_error_mean_m"] == pytest.approx(0.0, abs=1e-9)
    # 10 of every 100 ticks each foot is down when it should be up, or the reverse
    assert metrics["phase_agreement"] == pytest.approx(0.8, abs=0.02)
    assert metrics["foot_position_error_mean_m"] > 0.05
    assert metrics["cadence_ratio"] == pytest.approx(1.0)


def test_phase_agreement_counts_a_sole_rolled_onto_its_ball_as_not_flat():
    # the avatar's feet down all the time, except that the recorded feet are flat only
    # where the avatar's are not rolled: agreement comes from the roll alone
    trace = avatar_as_recorded()
    flat = trace.feet_contact.copy()
    down = np.ones_like(flat)
    roll = np.where(flat, 0.0, 0.3)
    rolled = dataclasses.replace(trace, feet_contact=down, feet_roll=roll)
    assert np.array_equal(rolled.feet_flat, flat)
    assert compute_metrics(rolled)["phase_agreement"] == 1.0
    assert compute_metrics(dataclasses.replace(trace, feet_contact=down))[
        "phase_agreement"
    ] == pytest.approx(float(np.mean(flat)))
    with pytest.raises(ValueError, match="feet_roll"):
        dataclasses.replace(trace, feet_roll=np.zeros((3, 2)))


def test_early_steps_have_a_negative_signed_timing_error():
    mean_abs, signed = touchdown_errors([0.9, 1.9, 3.05], [1.0, 2.0, 3.0])
    assert mean_abs == pytest.approx((0.1 + 0.1 + 0.05) / 3)
    assert signed == pytest.approx((-0.1 - 0.1 + 0.05) / 3)
    assert all(math.isnan(value) for value in touchdown_errors([], []))


def test_phase_agreement_counts_both_feet():
    contact = np.array([[True, True], [True, False], [False, False], [True, True]])
    flat = np.array([[True, True], [True, True], [True, False], [True, True]])
    assert phase_agreement(contact, flat) == pytest.approx(6 / 8)
    assert math.isnan(phase_agreement(np.zeros((0, 2), bool), np.zeros((0, 2), bool)))


def test_cadence_leaves_out_the_pauses_between_walks():
    walk = [0.0, 0.5, 1.0, 1.5, 10.0, 10.5, 11.0]
    assert cadence(walk) == pytest.approx(2.0)
    assert math.isnan(cadence([1.0]))
    assert math.isnan(cadence([0.0, 5.0]))


def test_foot_position_error_skips_untracked_frames():
    avatar = np.zeros((3, 2, 3))
    recorded = np.zeros((3, 2, 3))
    recorded[0, 0] = [0.3, 0.4, 0.0]  # 0.5 m off
    recorded[1, 1] = np.nan
    assert foot_position_error(avatar, recorded) == pytest.approx(0.5 / 5)
    assert math.isnan(foot_position_error(avatar, np.full((3, 2, 3), np.nan)))


def static_body(com_x: float, ticks: int = 200) -> float:
    polygon = sole_polygon(np.zeros(2), 0.0, 0.25, 0.10)
    com = np.tile([com_x, 0.0, 0.9], (ticks, 1))
    return whole_body_balance(np.arange(ticks) * DT, com, [polygon] * ticks)


def test_a_statically_balanced_pose_passes_the_avatars_own_balance():
    assert static_body(0.05) == 1.0


def test_a_pose_with_the_com_beyond_the_toes_fails_it():
    assert static_body(0.20) == 0.0  # the sole reaches 0.125 m forward


def test_balance_of_a_run_is_in_its_metrics():
    trace = avatar_as_recorded()
    count = len(trace.times)
    com = np.tile([10.0, 10.0, 0.9], (count, 1))  # far from every sole
    far = compute_metrics(trace_with_feet(trace.truth, trace.feet_contact, trace.feet_positions,
                                          trace.ankle_positions, com))
    assert far["whole_body_balance"] == 0.0
    assert math.isnan(compute_metrics(trace)["whole_body_balance"])  # no body CoM known


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: phase_agreement(np.zeros((3, 3)), np.zeros((3, 2))),
         "avatar_contact: expected shape (-1, 2) (-1: any), got (3, 3)"),
        (lambda: foot_position_error(np.zeros((3, 2, 3)), np.zeros((2, 2, 3))),
         "recorded_ankles: expected shape (3, 2, 3) (-1: any), got (2, 2, 3)"),
        (lambda: touchdown_errors([1.0], [1.0, 2.0]),
         "landings: expected two equal 1-D sequences, got (1,) and (2,)"),
        (lambda: whole_body_balance(np.zeros(2), np.zeros((2, 3)), []),
         "support_polygons: expected 2 polygons, got 0"),
    ],
)
def test_bad_input_is_refused_with_what_was_expected(call, message):
    with pytest.raises(ValueError) as error:
        call()
    assert str(error.value) == message


def test_method_means_compare_the_methods_on_the_same_clips():
    """A method with no touchdown error on a clip takes that clip out of every method's mean."""
    from footfall.evaluation.likeness_report import method_means, short_table

    def clip(name: str, cps: float, other: float) -> dict[str, object]:
        runs = {
            method: {"timing_error_mean_s": value, "phase_agreement": 0.8, "truth_steps": 10.0,
                     "truth_contact_stability": 0.4}
            for method, value in (("cps", cps), ("capture-point", other))
        }
        return {"name": name, "kind": "walking", "runs": runs}

    results = [clip("a", 0.10, 0.08), clip("b", math.nan, 0.01), clip("c", 0.06, 0.06)]
    means = method_means(results, ["cps", "capture-point"])
    assert means["cps"]["timing_error_mean_s"] == pytest.approx(0.08)
    assert means["capture-point"]["timing_error_mean_s"] == pytest.approx(0.07)  # not 0.05
    assert means["cps"]["clips:timing_error_mean_s"] == 2.0
    assert means["cps"]["phase_agreement"] == pytest.approx(0.8)
    assert means["cps"]["clips"] == 3.0
    table = short_table(results, ["cps", "capture-point"])
    assert "every method has it: touchdown error s 2" in table
