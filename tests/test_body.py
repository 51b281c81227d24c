import math

import numpy as np
import pytest
from body_poses import (
    NAN3,
    NAN4,
    feet_under_hips,
    random_upper_body_q,
    standing_targets,
    targets_from_state,
)

from footfall.client.body import Body, BodyConfig, BodyPose, BodyTargets
from footfall.client.body import kinematics as kinematics_module
from footfall.client.body import rotations as rotations_module
from footfall.client.body.body import TARGET_NAMES
from footfall.client.body.skeleton import SEGMENT_INDEX
from footfall.state import FootState, Skeleton

INDEX = SEGMENT_INDEX


@pytest.fixture(scope="module")
def body():
    return Body(BodyConfig(height_m=1.75, mass_kg=70.0))


def within_limits(body, q):
    return bool(np.all(q >= body.model.lower - 1e-12) and np.all(q <= body.model.upper + 1e-12))


def test_body_exposes_the_shared_skeleton(body):
    assert isinstance(body.skeleton, Skeleton)
    assert len(body.skeleton.joint_names) == 52
    assert body.skeleton.height_m == 1.75


@pytest.mark.parametrize("seed", range(12))
def test_random_reachable_targets_are_met_to_a_millimetre(body, seed):
    rng = np.random.default_rng(seed)
    body.reset()
    q = random_upper_body_q(body.model, rng)
    state = body.kinematics.forward(q)
    targets = targets_from_state(body, state, feet_under_hips(body, state, rng))
    pose = body.solve(targets)
    assert pose.upper_body_error_max_m <= 1e-3
    for name in ("waist", "head", "left_hand", "right_hand", "left_foot", "right_foot"):
        assert pose.errors[name] <= 1e-3, name
    assert within_limits(body, pose.joint_angles)


def test_exact_targets_of_the_rest_pose_are_met_exactly(body):
    body.reset()
    state = body.kinematics.forward(body.model.rest_pose())
    pose = body.solve(targets_from_state(body, state))
    for name in TARGET_NAMES:
        assert pose.errors[name] < 1e-5, name
    assert pose.errors["left_hand_orientation_rad"] < 1e-6
    np.testing.assert_allclose(pose.segment_positions, state.positions, atol=1e-3)


def test_pose_arrays_are_consistent(body):
    body.reset()
    rng = np.random.default_rng(4)
    q = random_upper_body_q(body.model, rng)
    state = body.kinematics.forward(q)
    pose = body.solve(targets_from_state(body, state, feet_under_hips(body, state, rng)))
    assert isinstance(pose, BodyPose)
    assert pose.joint_angles.shape == (52,)
    assert pose.segment_positions.shape == (21, 3)
    np.testing.assert_allclose(np.linalg.norm(pose.segment_orientations, axis=1), 1.0)
    again = body.kinematics.forward(pose.joint_angles)
    np.testing.assert_allclose(pose.segment_positions, again.positions)
    np.testing.assert_allclose(pose.com, body.kinematics.com(again))
    np.testing.assert_allclose(pose.joint_angles[:3], pose.segment_positions[INDEX["pelvis"]])


@pytest.mark.parametrize("seed", range(6))
def test_wild_targets_stay_within_limits_and_report_finite_errors(body, seed):
    rng = np.random.default_rng(100 + seed)
    body.reset()

    def point():
        return rng.uniform(-2.0, 2.0, 3) + np.array([0.0, 0.0, 1.0])

    def quaternion():
        q = rng.normal(size=4)
        return q / np.linalg.norm(q)

    targets = BodyTargets(
        waist_position=np.array([0.0, 0.0, 0.9]),
        waist_orientation=quaternion(),
        head_position=point(),
        head_orientation=quaternion(),
        left_hand_position=point(),
        left_hand_orientation=quaternion(),
        right_hand_position=point(),
        right_hand_orientation=quaternion(),
        left_foot=FootState(np.array([*rng.uniform(-1, 1, 2), 0.0]), rng.uniform(-4, 4), True),
        right_foot=FootState(np.array([*rng.uniform(-1, 1, 2), 0.0]), rng.uniform(-4, 4), False),
    )
    for _ in range(3):
        pose = body.solve(targets)
        assert within_limits(body, pose.joint_angles)
        assert all(math.isfinite(value) for value in pose.errors.values())
        assert np.isfinite(pose.segment_positions).all()
        assert pose.upper_body_error_max_m == max(
            pose.errors[name] for name in ("waist", "head", "left_hand", "right_hand")
        )


def reach_targets(body, hand):
    base = standing_targets(body)
    rest = body.kinematics.forward(body.model.rest_pose())
    lowered = rest.positions[INDEX["head"]] - np.array([0.0, 0.0, 0.03])
    return BodyTargets(
        waist_position=base.waist_position,
        waist_orientation=base.waist_orientation,
        head_position=lowered,
        head_orientation=np.array([1.0, 0.0, 0.0, 0.0]),
        left_hand_position=hand,
        left_hand_orientation=NAN4,
        right_hand_position=NAN3,
        right_hand_orientation=NAN4,
        left_foot=base.left_foot,
        right_foot=base.right_foot,
    )


def test_unreachable_hand_reports_its_error_and_reaches_straight_for_it(body):
    body.reset()
    far = np.array([0.3, 2.5, 1.3])
    pose = body.solve(reach_targets(body, far))
    shoulder = pose.segment_positions[INDEX["left_upper_arm"]]
    wrist = pose.segment_positions[INDEX["left_hand"]]
    arm = body._upper_arm_length + body._forearm_length
    assert pose.errors["left_hand"] == pytest.approx(np.linalg.norm(far - wrist))
    assert pose.errors["left_hand"] > np.linalg.norm(far - shoulder) - arm - 1e-6
    assert pose.errors["left_hand"] > 1.0
    assert pose.upper_body_error_max_m >= pose.errors["left_hand"]
    # Straight arm pointing at the target.
    elbow = pose.joint_angles[body.model.dof_index("left_elbow_flexion")]
    assert elbow < 0.1
    direction = (far - shoulder) / np.linalg.norm(far - shoulder)
    assert np.dot((wrist - shoulder) / np.linalg.norm(wrist - shoulder), direction) > 0.99
    assert within_limits(body, pose.joint_angles)
    # Feet and head keep their priority.
    assert pose.errors["left_foot"] < 1e-4 and pose.errors["right_foot"] < 1e-4
    assert pose.errors["head"] < 1e-3


def test_repeated_and_slowly_moving_unreachable_targets_give_steady_poses(body):
    body.reset()
    poses = [body.solve(reach_targets(body, np.array([0.3, 2.5, 1.3]))) for _ in range(8)]
    # The same targets tick after tick: the warm-started pose settles, it does not wander.
    settle = np.abs(poses[-1].joint_angles - poses[-2].joint_angles).max()
    assert settle < 1e-3
    second = poses[-1]
    previous = second.joint_angles
    largest_step = 0.0
    for k in range(60):
        angle = 0.02 * k
        hand = np.array([0.3 + 1.5 * np.sin(angle), 2.0 * np.cos(angle), 1.3])
        pose = body.solve(reach_targets(body, hand))
        largest_step = max(largest_step, float(np.abs(pose.joint_angles - previous).max()))
        previous = pose.joint_angles
    # 0.02 rad of target bearing per tick moves no joint by more than a few times that.
    assert largest_step < 0.1


def test_squat_reaches_the_waist_depth_with_knees_bending_forward(body):
    body.reset()
    rest = body.model.rest_pose()
    for depth in (0.1, 0.25, 0.35):
        pose = body.solve(standing_targets(body, waist=(0.0, 0.0, rest[2] - depth)))
        assert pose.errors["waist"] < 1e-9
        assert pose.errors["left_foot"] < 1e-3 and pose.errors["right_foot"] < 1e-3
        for side in ("left", "right"):
            knee = pose.segment_positions[INDEX[f"{side}_shank"]]
            hip = pose.segment_positions[INDEX[f"{side}_thigh"]]
            ankle = pose.segment_positions[INDEX[f"{side}_foot"]]
            # The knee is in front of the hip-ankle line (heading +x).
            assert knee[0] > 0.5 * (hip[0] + ankle[0]) + 0.02
            assert pose.joint_angles[body.model.dof_index(f"{side}_knee_flexion")] > 0.3


def test_a_waist_above_the_legs_reach_stands_the_body_on_tiptoe_not_off_the_tracker(body):
    body.reset()
    rest = body.model.rest_pose()
    flat = body.solve(standing_targets(body))
    pose = body.solve(standing_targets(body, waist=(0.0, 0.0, rest[2] + 0.05)))
    assert pose.errors["waist"] < 1e-9  # trackers first: the pelvis stays on the waist
    model, kinematics = body.model, body.kinematics
    state = kinematics.forward(pose.joint_angles)
    flat_state = kinematics.forward(flat.joint_angles)
    for side in ("left", "right"):
        toes, foot = INDEX[f"{side}_toes"], INDEX[f"{side}_foot"]
        # the ball (toe joint) stays where it stood, the heel rises, the toes stay flat
        assert np.allclose(state.positions[toes], flat_state.positions[toes], atol=2e-3)
        assert state.positions[foot][2] > flat_state.positions[foot][2] + 0.03
        assert abs(state.rotations[toes][2, 0]) < 0.02
        assert pose.errors[f"{side}_foot"] < 1e-3
        assert pose.joint_angles[model.dof_index(f"{side}_knee_flexion")] >= 0.0
    assert within_limits(body, pose.joint_angles)


def test_a_waist_beyond_what_tiptoes_reach_leaves_the_feet_to_report_the_rest(body):
    body.reset()
    rest = body.model.rest_pose()
    pose = body.solve(standing_targets(body, waist=(0.0, 0.0, rest[2] + 0.3)))
    assert pose.errors["waist"] < 1e-9 and pose.upper_body_error_max_m < 1e-3
    assert pose.errors["left_foot"] > 0.1 and pose.errors["right_foot"] > 0.1
    assert within_limits(body, pose.joint_angles)


def test_a_stance_foot_far_behind_rolls_onto_its_ball_and_one_far_ahead_onto_its_heel(body):
    body.reset()
    targets = standing_targets(body)
    rest = body.model.rest_pose()
    step = 0.55 * rest[2]  # a long stride: both soles beyond the straight legs' reach
    behind = FootState(np.array([-step, 0.09, 0.0]), 0.0, True)
    ahead = FootState(np.array([step, -0.09, 0.0]), 0.0, True)
    pose = body.solve(
        BodyTargets(**{**targets.__dict__, "left_foot": behind, "right_foot": ahead})  # type: ignore[arg-type]
    )
    state = body.kinematics.forward(pose.joint_angles)
    left, right = state.rotations[INDEX["left_foot"]], state.rotations[INDEX["right_foot"]]
    assert left[2, 0] < -0.1  # the back foot's nose points down: heel up, on the ball
    assert right[2, 0] > 0.1  # the front foot's nose points up: toes up, on the heel
    assert pose.errors["waist"] < 1e-9


@pytest.mark.parametrize("in_contact", [True, False])
def test_a_foot_asking_for_a_heel_rise_turns_about_its_ball_by_that_angle(body, in_contact):
    body.reset()
    targets = standing_targets(body)
    flat = body.solve(targets)
    flat_state = body.kinematics.forward(flat.joint_angles)
    body.reset()
    left = targets.left_foot
    pushing = FootState(left.position.copy(), left.yaw, in_contact, math.radians(20.0))
    pose = body.solve(BodyTargets(**{**targets.__dict__, "left_foot": pushing}))  # type: ignore[arg-type]
    state = body.kinematics.forward(pose.joint_angles)
    toes, foot = INDEX["left_toes"], INDEX["left_foot"]
    # heel up by the angle asked (the foot's nose points down), ball where it stood, toes flat
    pitch = math.asin(-float(state.rotations[foot][2, 0]))
    assert pitch == pytest.approx(math.radians(20.0), abs=2e-3)
    assert np.allclose(state.positions[toes], flat_state.positions[toes], atol=2e-3)
    assert abs(state.rotations[toes][2, 0]) < 0.02
    assert pose.errors["left_foot"] < 1e-3
    # the other foot asked for nothing and stays flat
    assert abs(state.rotations[INDEX["right_foot"]][2, 0]) < 1e-6


def test_swing_foot_out_of_reach_is_reported_not_forced(body):
    body.reset()
    targets = standing_targets(body)
    swing = FootState(np.array([0.0, 0.09, 0.8]), 0.0, False)
    pose = body.solve(
        BodyTargets(**{**targets.__dict__, "left_foot": swing})  # type: ignore[arg-type]
    )
    assert pose.errors["left_foot"] > 0.1
    assert pose.errors["waist"] < 1e-9
    assert within_limits(body, pose.joint_angles)


def test_without_waist_orientation_the_heading_follows_the_feet(body):
    body.reset()
    targets = standing_targets(body, yaw=1.0)
    pose = body.solve(BodyTargets(**{**targets.__dict__, "waist_orientation": NAN4}))
    w, x, y, z = pose.segment_orientations[INDEX["pelvis"]]
    assert 2.0 * math.atan2(z, w) == pytest.approx(1.0, abs=1e-9)
    assert math.isnan(pose.errors["head"]) and math.isnan(pose.errors["left_hand"])


def test_untracked_hands_hang_below_the_shoulders(body):
    body.reset()
    pose = body.solve(standing_targets(body))
    for side in ("left", "right"):
        wrist = pose.segment_positions[INDEX[f"{side}_hand"]]
        shoulder = pose.segment_positions[INDEX[f"{side}_upper_arm"]]
        assert wrist[2] < shoulder[2] - 0.4
    assert math.isnan(pose.errors["left_hand"])


def test_standing_whole_body_com_is_over_the_feet(body):
    body.reset()
    pose = body.solve(standing_targets(body))
    feet = pose.segment_positions[[INDEX["left_foot"], INDEX["right_foot"]]]
    assert feet[:, 0].min() - 0.05 < pose.com[0] < feet[:, 0].max() + 0.15
    assert abs(pose.com[1]) < 0.01
    assert 0.45 * 1.75 < pose.com[2] < 0.6 * 1.75


def test_dls_method_converges_when_warm_started_tick_after_tick():
    body = Body(BodyConfig(method="dls"))
    rng = np.random.default_rng(21)
    q = random_upper_body_q(body.model, rng)
    state = body.kinematics.forward(q)
    targets = targets_from_state(body, state, feet_under_hips(body, state, rng))
    errors = [body.solve(targets).upper_body_error_max_m for _ in range(6)]
    assert errors[-1] <= 1e-3
    assert errors[-1] <= errors[0]
    assert within_limits(body, body.joint_angles)


def _dls_poses():
    """Poses of a DLS body solving random targets, then a hand sweeping out of reach."""
    body = Body(BodyConfig(method="dls"))
    rng = np.random.default_rng(31)
    poses = []
    for _ in range(4):
        q = random_upper_body_q(body.model, rng)
        state = body.kinematics.forward(q)
        targets = targets_from_state(body, state, feet_under_hips(body, state, rng))
        poses += [body.solve(targets) for _ in range(3)]
    for k in range(20):
        hand = np.array([0.3 + 1.5 * np.sin(0.05 * k), 2.0 * np.cos(0.05 * k), 1.3])
        poses.append(body.solve(reach_targets(body, hand)))
    return poses


@pytest.mark.skipif(
    not kinematics_module.KINEMATICS_COMPILED, reason="client/body/_kinematics.c is not built"
)
def test_the_dls_solves_the_same_on_the_numpy_kinematics(monkeypatch):
    compiled = _dls_poses()
    monkeypatch.setattr(kinematics_module, "_kernel", None)
    monkeypatch.setattr(rotations_module, "_kernel", None)
    twin = _dls_poses()
    # The twins' world poses differ by rounding (~1e-16: numpy's matmul rounds its
    # own way). The DLS stops at a tolerance and warm-starts from the last tick,
    # so that moves where it stops, measured at 1.5e-7 rad after 32 ticks: a
    # micrometre at the hands, against the millimetre the DLS aims for.
    for index, (got, expected) in enumerate(zip(compiled, twin, strict=True)):
        assert got.refined and expected.refined
        np.testing.assert_allclose(got.joint_angles, expected.joint_angles, rtol=0.0, atol=1e-6,
                                   err_msg=f"pose {index}")
        np.testing.assert_allclose(got.segment_positions, expected.segment_positions, rtol=0.0,
                                   atol=1e-6, err_msg=f"pose {index}")
        assert got.upper_body_error_max_m == pytest.approx(expected.upper_body_error_max_m,
                                                           abs=1e-6)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"waist_position": np.zeros(2)}, "waist_position: expected shape (3,), got (2,)"),
        (
            {"head_position": np.array([0.0, np.nan, 1.0])},
            "head_position: expected finite values or all NaN, got [0.0, nan, 1.0]",
        ),
        (
            {"head_orientation": np.array([2.0, 0.0, 0.0, 0.0])},
            "head_orientation: expected a unit quaternion, got norm 2",
        ),
        ({"left_foot": "left"}, "left_foot: expected a FootState, got str"),
    ],
)
def test_malformed_targets_are_rejected_with_the_field_named(body, change, message):
    fields = standing_targets(body).__dict__
    with pytest.raises(ValueError) as error:
        BodyTargets(**{**fields, **change})
    assert str(error.value) == message


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"colour": (2.0, 0.0, 0.0)},
            "colour: expected three numbers in [0, 1], got (2.0, 0.0, 0.0)",
        ),
        ({"method": "magic"}, "method: expected 'hybrid' or 'dls', got 'magic'"),
        ({"height_m": 4.0}, "height_m: expected a finite height in [0.5, 2.5] m, got 4.0"),
    ],
)
def test_bad_configuration_is_rejected(kwargs, message):
    with pytest.raises(ValueError) as error:
        Body(BodyConfig(**kwargs))
    assert str(error.value) == message


def test_solve_rejects_what_is_not_targets(body):
    with pytest.raises(ValueError) as error:
        body.solve("targets")  # type: ignore[arg-type]
    assert str(error.value) == "targets: expected BodyTargets, got str"


@pytest.mark.parametrize("left_foot", [(0.3, -0.12), (0.25, -0.09), (0.2, -0.05), (-0.25, -0.1)])
def test_a_leg_crossing_in_front_of_the_other_does_not_go_through_it(body, left_foot):
    from footfall.client.body import scalar

    body.reset()
    # The left sole lands across the right one (the right foot is at y = -0.09).
    pose = body.solve(
        standing_targets(
            body, waist=(0.05, 0.0, 0.88), left_foot=left_foot, right_foot=(0.0, -0.09)
        )
    )
    assert pose.errors["left_foot"] < 1e-3 and pose.errors["right_foot"] < 1e-3
    state = body.kinematics.forward(pose.joint_angles)
    ends = body.kinematics.distal_points(state)
    radii = body.skeleton.radii

    def gap(a, b):
        i, k = INDEX[a], INDEX[b]
        return (
            scalar.segment_distance(
                tuple(state.positions[i]), tuple(ends[i]), tuple(state.positions[k]), tuple(ends[k])
            )
            - radii[i]
            - radii[k]
        )

    assert gap("left_shank", "right_shank") >= 0.0
    assert gap("left_shank", "right_thigh") >= 0.0
    assert gap("left_thigh", "right_shank") >= 0.0


def test_a_headset_target_is_met_through_the_head_orientation():
    from footfall.client.profile import TrackerOffsets, joint_positions
    from footfall.client.tracking import HEAD

    offsets = TrackerOffsets(head_m=(0.08, 0.0, 0.1))
    body = Body(BodyConfig())
    rng = np.random.default_rng(31)
    q = random_upper_body_q(body.model, rng)
    state = body.kinematics.forward(q)
    plain = targets_from_state(body, state, feet_under_hips(body, state, rng))
    head = INDEX["head"]
    headset = state.positions[head] + state.rotations[head] @ np.array(offsets.head_m)
    trackers = np.stack([headset, plain.left_hand_position, plain.right_hand_position,
                         plain.waist_position])  # fmt: skip
    orientations = np.stack([plain.head_orientation, plain.left_hand_orientation,
                             plain.right_hand_orientation, plain.waist_orientation])  # fmt: skip
    joint = joint_positions(trackers, orientations, offsets)[HEAD]
    pose = body.solve(BodyTargets(**{**plain.__dict__, "head_position": joint}))
    assert pose.errors["head"] < 1e-3
    np.testing.assert_allclose(pose.segment_positions[head], state.positions[head], atol=1e-3)
    with pytest.raises(ValueError) as error:
        TrackerOffsets(head_m=(0.0, 0.0, 2.0))
    assert str(error.value) == (
        "head_m: expected three finite offsets within 0.3 m, got (0.0, 0.0, 2.0)"
    )


def test_a_hand_sweeping_in_front_of_the_chest_is_met_without_flips(body):
    body.reset()
    base = reach_targets(body, np.array([0.4, 0.45, 1.3]))
    previous = None
    largest_step = largest_move = 0.0
    for k in range(60):
        # From out to the left side to in front of the chest, rising.
        s = k / 59.0
        hand = np.array([0.3 + 0.1 * np.sin(np.pi * s), 0.45 - 0.5 * s, 1.25 + 0.2 * s])
        pose = body.solve(BodyTargets(**{**base.__dict__, "left_hand_position": hand}))
        assert pose.errors["left_hand"] < 1e-3, k
        assert within_limits(body, pose.joint_angles)
        if previous is not None:
            step = np.abs(pose.joint_angles - previous.joint_angles).max()
            move = np.abs(pose.segment_positions - previous.segment_positions).max()
            largest_step, largest_move = max(largest_step, step), max(largest_move, move)
        previous = pose
    # ~1 cm of hand motion per tick: no joint turns by more than ~20 degrees, nothing
    # moves by more than a few centimetres.
    assert largest_step < 0.35
    assert largest_move < 0.07


def test_a_head_beyond_the_spine_of_a_tilted_pelvis_tilts_the_pelvis_not_the_head(body):
    body.reset()
    targets = standing_targets(body)
    rest_positions = body.kinematics.forward(body.model.rest_pose()).positions
    torso = rest_positions[INDEX["head"]] - rest_positions[INDEX["pelvis"]]
    tilt = math.radians(40.0)  # the waist tracker tilted back, the trunk upright
    tilted = np.array([math.cos(tilt / 2), 0.0, -math.sin(tilt / 2), 0.0])
    head = targets.waist_position + 0.99 * torso
    upright = np.array([1.0, 0.0, 0.0, 0.0])
    pose = body.solve(BodyTargets(**{
        **targets.__dict__, "waist_orientation": tilted, "head_position": head,
        "head_orientation": upright,
    }))  # type: ignore[arg-type]
    assert pose.errors["head"] < 1e-3 and pose.errors["waist"] < 1e-9
    # the pelvis gave way by what the spine could not bend: part of the 40 degrees
    assert 0.05 < pose.errors["waist_orientation_rad"] < tilt
    # a reachable head leaves the tracked pelvis orientation alone
    pose = body.solve(BodyTargets(**{
        **targets.__dict__, "head_position": targets.waist_position + 0.97 * torso,
        "head_orientation": upright,
    }))  # type: ignore[arg-type]
    assert pose.errors["waist_orientation_rad"] < 1e-6 and pose.errors["head"] < 1e-3


def test_the_closed_form_roll_is_the_first_angle_a_dense_search_finds():
    from footfall.client.body import scalar
    from footfall.client.body.body import _roll_angle

    rng = np.random.default_rng(7)
    for _ in range(300):
        n = tuple(rng.normal(size=3) / 1.0)
        n = tuple(np.array(n) / np.linalg.norm(n))
        w = tuple(rng.normal(size=3) * 0.5)
        v = tuple(rng.normal(size=3) * 0.1)
        sign = float(rng.choice([-1.0, 1.0]))
        limit = float(rng.uniform(0.2, 1.0))
        distance = np.linalg.norm(np.add(w, v))
        reach = float(distance * rng.uniform(0.8, 0.999))  # out of reach at no roll

        grid = np.linspace(0.0, limit, 20001)
        angle = sign * grid[:, None]  # Rodrigues, on the whole grid at once
        rolled = (np.multiply(v, np.cos(angle)) + np.multiply(np.cross(n, v), np.sin(angle))
                  + np.multiply(n, np.dot(n, v)) * (1.0 - np.cos(angle)))  # fmt: skip
        misses = np.linalg.norm(np.add(w, rolled), axis=1) - reach
        # (the scalar rotation the body uses agrees with it)
        middle = scalar.apply(scalar.axis_angle_rotation(n, sign * grid[10000]), v)
        assert np.allclose(middle, rolled[10000])
        inside = np.flatnonzero(misses <= 0.0)
        expected = grid[inside[0]] if inside.size else grid[int(np.argmin(misses))]
        assert _roll_angle(w, v, n, sign, reach, limit) == pytest.approx(expected, abs=1e-3)
