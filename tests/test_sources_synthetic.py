"""Synthetic motions (footfall.client.sources.synthetic, footfall.client.sources.ipm_walk).

Determinism, human-like kinematics, and the dynamic consistency of the
``ipm`` walks: the SPEC §1 measured ZMP of the generated pelvis dwells on the
footprints.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from footfall.client.sources import load_recording
from footfall.client.sources.ipm_walk import FootstepPlan, ipm_walk, zmp_knots
from footfall.client.sources.rotations import matrix_from_quaternion, yaw_from_quaternion
from footfall.client.sources.synthetic import (
    DEFAULTS,
    HEAD_FRACTION,
    PELVIS_FRACTION,
    SHOULDER_FRACTION,
    SHOULDER_HALF_WIDTH_FRACTION,
    SYNTHETIC_MOTIONS,
    WRIST_FRACTION,
    SyntheticOptions,
    generate,
    parse_options,
    plan_walk,
    walk_height,
)
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, RIGHT_HAND
from footfall.evaluation.metrics import truth_footsteps
from footfall.evaluation.reference import contact_stability, reference_zmp
from footfall.solver.polygons import contains, convex_hull

WALKS = ("figure8", "figure8-height")
KINEMATIC = SyntheticOptions(duration_s=30.0, model="kinematic")


def _measured_zmp(positions: np.ndarray, dt: float) -> np.ndarray:
    """SPEC §1 ZMP of ``(T, 3)`` samples with 3-point second differences (interior samples)."""
    acceleration = (positions[2:] - 2.0 * positions[1:-1] + positions[:-2]) / dt**2
    lam = (9.81 + acceleration[:, 2]) / positions[1:-1, 2]
    return positions[1:-1, :2] - acceleration[:, :2] / lam[:, None]


def _plan(motion: str, options: SyntheticOptions, seed: int = 0) -> FootstepPlan:
    return plan_walk(options, np.random.default_rng(seed))[2]


def _sole(footprint: np.ndarray, length: float = 0.25, width: float = 0.10) -> np.ndarray:
    """Corners ``(4, 2)`` of a sole centred on a footprint ``(x, y, yaw)``."""
    c, s = np.cos(footprint[2]), np.sin(footprint[2])
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * [0.5 * length, 0.5 * width]
    return footprint[:2] + local @ np.array([[c, s], [-s, c]])


def _support_polygons(times: np.ndarray, plan: FootstepPlan) -> list[np.ndarray]:
    """Hull of the planned soles in contact at each time (a swinging foot is not)."""
    fp = plan.footprints
    polygons = []
    for t in times:
        if plan.steps == 0 or t < plan.lift_times[0] or t > plan.land_times[-1]:
            index = 1 if plan.steps == 0 or t < plan.lift_times[0] else plan.steps + 1
            corners = [_sole(fp[index - 1]), _sole(fp[index])]
        else:
            step = int(np.searchsorted(plan.lift_times, t, side="right")) - 1
            stance = step + 1
            corners = [_sole(fp[stance])]
            if t > plan.land_times[step]:  # double support with the next footprint
                corners.append(_sole(fp[stance + 1]))
        polygons.append(convex_hull(np.concatenate(corners)))
    return polygons


@pytest.mark.parametrize("motion", SYNTHETIC_MOTIONS)
def test_deterministic_finite_and_unit_quaternions(motion: str) -> None:
    options = DEFAULTS[motion]
    a = generate(motion, options, seed=3)
    b = generate(motion, options, seed=3)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.orientations, b.orientations)
    assert np.isfinite(a.positions).all() and np.isfinite(a.orientations).all()
    np.testing.assert_allclose(np.linalg.norm(a.orientations, axis=2), 1.0, atol=1e-9)
    assert len(a.times) == round(options.duration_s * 100) + 1
    # Head above pelvis above hands' lowest point; no part below the floor.
    assert (a.positions[..., 2] >= 0).all()
    assert (a.positions[:, HEAD, 2] > a.positions[:, PELVIS, 2]).all()


@pytest.mark.parametrize("model", ["ipm", "kinematic"])
def test_figure8_walks_at_speed_with_sway_and_bob(model: str) -> None:
    options = SyntheticOptions(duration_s=30.0, speed_mps=1.0, height_m=1.75, model=model)
    recording = generate("figure8", options)
    pelvis = recording.positions[:, PELVIS]
    walking = (recording.times > 3.0) & (recording.times < 27.0)
    velocity = np.gradient(pelvis[:, :2], recording.times, axis=0)
    speed = np.linalg.norm(velocity, axis=1)[walking]
    assert 0.9 < np.median(speed) < 1.1
    # Waist tracker at 0.53 H; vertical bob 2-4 cm peak to peak while walking.
    assert abs(np.median(pelvis[:, 2]) - 0.53 * 1.75) < 0.01
    bob = np.ptp(pelvis[walking, 2])
    assert 0.02 <= bob <= 0.04
    # Lateral sway: distance of the pelvis from the motion without sway. Kinematic:
    # 2-4 cm peak to peak by construction; ipm: what the pendulum does on
    # footprints ±0.09 m beside the path (about ±3-4 cm, as in human walking).
    ideal = generate("figure8", replace(options, sway=0.0)).positions[:, PELVIS]
    lateral = np.linalg.norm(pelvis[walking, :2] - ideal[walking, :2], axis=1)
    low, high = (0.01, 0.03) if model == "kinematic" else (0.02, 0.05)
    assert low <= lateral.max() <= high
    # The path is a figure-eight of the requested size.
    assert 3.9 < np.ptp(pelvis[:, 0]) < 4.1 and 1.9 < np.ptp(pelvis[:, 1]) < 2.1


@pytest.mark.parametrize("model", ["ipm", "kinematic"])
def test_figure8_orientations_agree_with_travel_and_body(model: str) -> None:
    recording = generate("figure8", SyntheticOptions(duration_s=20.0, model=model))
    pelvis = recording.positions[:, PELVIS]
    # Walking direction as in the mocap README: horizontal velocity over ±0.5 s
    # (the pendulum's sway turns the instantaneous velocity by ±10°).
    velocity = np.zeros((len(pelvis), 2))
    velocity[50:-50] = pelvis[100:, :2] - pelvis[:-100, :2]
    walking = np.linalg.norm(velocity, axis=1) > 0.8
    travel = np.arctan2(velocity[:, 1], velocity[:, 0])
    yaw = yaw_from_quaternion(recording.orientations[:, PELVIS])
    error = np.degrees(np.abs(np.angle(np.exp(1j * (yaw - travel)))))[walking]
    assert np.median(error) < 6.0 and error.max() < 15.0
    # Left hand on the pelvis' +y side, right hand on its -y side.
    rotation = matrix_from_quaternion(recording.orientations[:, PELVIS])
    left_axis = rotation[:, :, 1]
    for part, sign in ((LEFT_HAND, 1.0), (RIGHT_HAND, -1.0)):
        offset = recording.positions[:, part] - pelvis
        assert (sign * np.sum(offset * left_axis, axis=1) > 0.1).all()
    # Hanging hands: fingers (left y, right -y) point down.
    left_fingers = matrix_from_quaternion(recording.orientations[:, LEFT_HAND])[:, :, 1]
    right_fingers = -matrix_from_quaternion(recording.orientations[:, RIGHT_HAND])[:, :, 1]
    assert (left_fingers[:, 2] < -0.9).all() and (right_fingers[:, 2] < -0.9).all()


@pytest.mark.parametrize("model", ["ipm", "kinematic"])
def test_figure8_height_varies_the_com_height_by_depth(model: str) -> None:
    recording = generate("figure8-height", replace(DEFAULTS["figure8-height"], model=model))
    flat = generate("figure8", replace(DEFAULTS["figure8"], model=model))
    drop = flat.positions[:, PELVIS, 2] - recording.positions[:, PELVIS, 2]
    assert 0.24 <= drop.max() <= 0.25 and drop.min() >= 0
    horizontal = np.linalg.norm(recording.positions[:, :, :2] - flat.positions[:, :, :2], axis=2)
    if model == "kinematic":
        assert horizontal.max() < 1e-9
    else:  # same footprints; a lower pendulum (larger λ) sways a little differently
        assert 1e-4 < horizontal.max() < 0.05
        np.testing.assert_array_equal(recording.truth, flat.truth)


@pytest.mark.parametrize("motion", WALKS)
def test_ipm_walk_measured_zmp_reproduces_the_reference(motion: str) -> None:
    options = DEFAULTS[motion]
    recording = generate(motion, options, seed=2)
    path, gait, plan = plan_walk(options, np.random.default_rng(2))
    depth = options.depth_m if motion == "figure8-height" else 0.0
    walk = ipm_walk(
        recording.times,
        walk_height(recording.times, options, plan, depth),
        plan,
        gait.roll_m,
        gait.transfer_s,
    )
    pelvis = recording.positions[:, PELVIS]
    np.testing.assert_allclose(pelvis[:, :2], walk.com, atol=1e-12)
    zmp = _measured_zmp(pelvis, 0.01)
    assert np.abs(zmp - walk.zmp[1:-1]).max() < 1e-6
    # The reference dwells on the stance footprint (heel to toe, ±roll) in single support.
    times = recording.times[1:-1]
    for step in range(plan.steps):
        single = (times >= plan.lift_times[step]) & (times <= plan.land_times[step])
        offset = np.linalg.norm(zmp[single] - plan.footprints[step + 1, :2], axis=1)
        assert offset.max() <= gait.roll_m + 1e-6
    # Always inside the planned support polygon (with a 1 cm margin), double support included.
    polygons = _support_polygons(times, plan)
    inside = [contains(polygon, point, 0.01) for polygon, point in zip(polygons, zmp, strict=True)]
    assert all(inside)
    # The CoM is at rest over the midpoint of the feet before the start and after the end.
    start_mid = plan.footprints[:2, :2].mean(axis=0)
    end_mid = plan.footprints[-2:, :2].mean(axis=0)
    before, after = recording.times <= plan.start_s, recording.times >= plan.end_s
    assert np.abs(pelvis[before, :2] - start_mid).max() < 1e-9
    assert np.abs(pelvis[after, :2] - end_mid).max() < 1e-9
    assert plan.steps >= 40 and recording.times[-1] - plan.end_s >= 1.0


def test_ipm_walk_is_consistent_at_other_rates_and_zmp_follows_the_knots() -> None:
    options = SyntheticOptions(duration_s=12.0, speed_mps=1.3)
    # 60 Hz samples of a motion solved at 120 Hz: the 60 Hz measured ZMP within a few mm
    # but within a sample of a corner of r(t), where it moves at up to 7 m/s.
    recording = generate("figure8", options, rate_hz=60.0)
    path, gait, plan = plan_walk(options, np.random.default_rng(0))
    zmp = _measured_zmp(recording.positions[:, PELVIS], 1.0 / 60.0)
    times = recording.times[1:-1]
    knot_times, knot_points = zmp_knots(plan, gait.roll_m)
    reference = np.stack([np.interp(times, knot_times, knot_points[:, a]) for a in (0, 1)], 1)
    walking = (times >= plan.lift_times[0]) & (times <= plan.land_times[-1])
    # Between the two anticipatory transfers the ZMP is the piecewise-linear plan.
    error = np.linalg.norm(zmp - reference, axis=1)[walking]
    assert np.percentile(error, 90) < 0.002 and error.max() < 0.025
    # Cadence 1.0 + 0.7 v (±3 %) at 1.3 m/s: 1.8-2.0 steps/s, 0.65-0.72 m steps.
    assert 1.8 <= 1.0 / plan.period_s <= 2.0
    assert 0.2 * plan.period_s == pytest.approx(plan.lift_times[1] - plan.land_times[0])


def test_ipm_walk_cadence_option_and_yardstick_ceiling() -> None:
    options = parse_options("figure8", {"cadence": "1.6", "duration": "20"})
    recording = generate("figure8", options)
    plan = _plan("figure8", options)
    assert plan.period_s == pytest.approx(1.0 / 1.6)
    assert plan.steps == int((20.0 - 2.0 - 1.2) * 1.6)
    # The SPEC §7 yardstick (filtered ZMP) on the ideal feet: the ideal walk scores ~1.
    zmp = reference_zmp(recording.times, recording.positions[:, PELVIS], 0.0)
    stability = contact_stability(zmp, _support_polygons(recording.times, plan), None)
    assert stability >= 0.99


@pytest.mark.parametrize("motion", WALKS)
def test_ipm_walk_truth_feet_give_the_planned_footsteps(motion: str) -> None:
    recording = generate(motion, DEFAULTS[motion], seed=4)
    plan = _plan(motion, DEFAULTS[motion], seed=4)
    assert recording.has_truth and np.isfinite(recording.truth).all()
    steps = truth_footsteps(recording.times, recording.truth)
    # truth_steps = every swing (the first placements do not count; the closing step does).
    assert len(steps) == plan.steps
    sides = [1 if step.foot == 0 else -1 for step in steps]
    assert sides == plan.sides[2:].tolist()
    landed = np.array([step.position for step in steps])
    np.testing.assert_allclose(landed, plan.footprints[2:, :2], atol=0.005)
    starts = np.array([step.start_time_s for step in steps])
    assert np.abs(starts - plan.land_times).max() < 0.06
    # Feet on the floor in stance, never below it; the stance foot is still.
    assert recording.truth[..., 2].min() >= 0.0
    stance_side = 0 if plan.sides[1] == 1 else 1
    standing = recording.times < plan.lift_times[0]
    assert np.ptp(recording.truth[standing, stance_side, :2], axis=0).max() == 0.0


def test_kinematic_model_stays_reachable_and_models_validate() -> None:
    kinematic = load_recording("synthetic:figure8?model=kinematic&duration=10")
    direct = generate("figure8", SyntheticOptions(duration_s=10.0, model="kinematic"))
    np.testing.assert_allclose(kinematic.positions, direct.positions, atol=1e-9)
    assert not direct.has_truth
    # The kinematic model is the former generator, unchanged (values of its last version).
    np.testing.assert_allclose(
        direct.positions[[300, 650], PELVIS],
        [
            [0.931032289834, 0.84740848427, 0.941764267856],
            [1.001345289519, -0.889541160959, 0.941731717975],
        ],
        atol=1e-9,
    )
    np.testing.assert_allclose(
        direct.positions[650, LEFT_HAND],
        [1.011367634264, -1.121704223147, 0.875980612713],
        atol=1e-9,
    )
    ipm = generate("figure8", SyntheticOptions(duration_s=10.0))
    assert np.abs(ipm.positions[:, PELVIS] - direct.positions[:, PELVIS]).max() > 0.01
    with pytest.raises(ValueError, match="model: expected one of ipm, kinematic, got 'pendulum'"):
        parse_options("figure8", {"model": "pendulum"})
    # standing and squat have one (closed-form) model: the option does not change them.
    for motion in ("standing", "squat"):
        a = generate(motion, parse_options(motion, {"model": "ipm", "duration": "3"}))
        b = generate(motion, parse_options(motion, {"model": "kinematic", "duration": "3"}))
        np.testing.assert_array_equal(a.positions, b.positions)
    with pytest.raises(
        ValueError,
        match=r"cadence_steps_per_s: expected 0 \(from the speed\) or a number in \[0.5, 4.0\], "
        r"got 0.2",
    ):
        parse_options("figure8", {"cadence": "0.2"})


@pytest.mark.parametrize("duration", [0.1, 3.0, 3.3])
def test_ipm_walk_too_short_to_step_stands_still(duration: float) -> None:
    recording = generate("figure8", SyntheticOptions(duration_s=duration))
    pelvis = recording.positions[:, PELVIS]
    assert np.abs(pelvis - pelvis[0]).max() < 1e-12
    assert np.isfinite(recording.truth).all()
    assert truth_footsteps(recording.times, recording.truth) == []


def test_standing_sways_a_little_and_hands_work_in_front() -> None:
    recording = generate("standing", DEFAULTS["standing"], seed=5)
    pelvis = recording.positions[:, PELVIS]
    assert np.ptp(pelvis[:, 0]) < 0.05 and np.ptp(pelvis[:, 1]) < 0.05
    assert 0.002 < np.std(pelvis[:, 0]) < 0.01
    hands = recording.positions[:, [LEFT_HAND, RIGHT_HAND]]
    assert (hands[..., 0] > 0.1).all()  # in front of the body, at the bench
    assert np.ptp(hands[:, 0, 1]) > 0.2  # reaches sideways


def test_squat_goes_down_by_depth_and_picks_up() -> None:
    recording = generate("squat", SyntheticOptions(duration_s=8.0, depth_m=0.4, period_s=4.0))
    pelvis_z = recording.positions[:, PELVIS, 2]
    assert 0.38 <= np.ptp(pelvis_z) <= 0.43
    hands_z = recording.positions[:, LEFT_HAND, 2]
    assert hands_z.min() < 0.35  # the pick-up reaches down toward the floor...
    # ...as far as the actor's arms reach, from its shoulders at that moment
    height = 1.75
    lean = np.arccos(np.clip(
        (recording.positions[:, HEAD, 2] - pelvis_z) / ((HEAD_FRACTION - PELVIS_FRACTION) * height),
        -1.0, 1.0,
    ))
    shoulder = recording.positions[:, PELVIS].copy()
    shoulder[:, 0] += (SHOULDER_FRACTION - PELVIS_FRACTION) * height * np.sin(lean)
    shoulder[:, 2] += (SHOULDER_FRACTION - PELVIS_FRACTION) * height * np.cos(lean)
    arm = (SHOULDER_FRACTION - WRIST_FRACTION) * height
    for hand, side in ((LEFT_HAND, 1.0), (RIGHT_HAND, -1.0)):
        shoulder[:, 1] = side * SHOULDER_HALF_WIDTH_FRACTION * height
        reach = np.linalg.norm(recording.positions[:, hand] - shoulder, axis=1)
        assert reach.max() <= arm * (1.0 + 1e-9)


def test_options_parse_and_validate() -> None:
    options = parse_options("figure8", {"speed": "1.5", "size": "6"})
    assert options.speed_mps == 1.5 and options.size_m == 6.0
    with pytest.raises(ValueError, match=r"height_m: expected a number in \[0.5, 2.5\], got 3.0"):
        parse_options("standing", {"height": "3"})
    with pytest.raises(ValueError, match="rate_hz: expected a finite value > 0, got -1"):
        generate("figure8", rate_hz=-1)


def test_noise_is_seeded() -> None:
    options = SyntheticOptions(duration_s=2.0, noise_m=0.001)
    a = generate("standing", options, seed=1)
    b = generate("standing", options, seed=1)
    clean = generate("standing", SyntheticOptions(duration_s=2.0), seed=1)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert 0.0005 < np.std(a.positions - clean.positions) < 0.002


@pytest.mark.parametrize("motion", ["figure8", "standing"])
def test_x_and_y_options_move_the_whole_motion_and_its_feet(motion: str) -> None:
    here = load_recording(f"synthetic:{motion}?duration=4")
    there = load_recording(f"synthetic:{motion}?duration=4&x=1.5&y=-2.5")
    shift = np.array([1.5, -2.5, 0.0])
    np.testing.assert_allclose(there.positions, here.positions + shift, atol=1e-12)
    np.testing.assert_array_equal(there.orientations, here.orientations)
    finite = np.isfinite(here.truth)
    np.testing.assert_array_equal(np.isfinite(there.truth), finite)
    np.testing.assert_allclose(there.truth[finite], (here.truth + shift)[finite], atol=1e-12)
    with pytest.raises(ValueError, match=r"^origin_y_m: expected a number in"):
        load_recording(f"synthetic:{motion}?y=5000")
