import numpy as np
import pytest

from footfall.client.body import anthropometry
from footfall.client.body.kinematics import forward_kinematics
from footfall.client.body.skeleton import (
    MIRROR,
    SEGMENT_INDEX,
    SEGMENT_NAMES,
    build_model,
    to_skeleton,
)
from footfall.state import Skeleton


@pytest.fixture(scope="module")
def model():
    return build_model(1.75, 70.0)


def test_tree_has_52_named_degrees_of_freedom_and_parents_first(model):
    assert model.n_dofs == 52
    assert len(set(model.joint_names)) == model.n_dofs
    assert model.parents[0] == -1
    assert all(0 <= model.parents[k] < k for k in range(1, model.n_segments))
    for name in (
        "lumbar_flexion",
        "thoracic_rotation",
        "neck_flexion",
        "head_rotation",
        "left_clavicle_elevation",
        "right_shoulder_rotation",
        "left_elbow_flexion",
        "right_forearm_supination",
        "left_wrist_flexion",
        "right_hip_abduction",
        "left_knee_flexion",
        "right_ankle_inversion",
        "left_toe_dorsiflexion",
    ):
        model.dof_index(name)


def test_segment_masses_come_from_the_table(model):
    table = anthropometry.segment_parameters(1.75, 70.0, "male")
    assert model.masses.sum() == pytest.approx(70.0, abs=0.02)
    expected = {
        "pelvis": "lower_trunk",
        "abdomen": "middle_trunk",
        "thorax": "upper_trunk_cervicale",
        "head": "head_cervicale",
        "left_upper_arm": "upper_arm",
        "right_forearm": "forearm",
        "left_hand": "hand_dactylion",
        "right_thigh": "thigh",
        "left_shank": "shank_ankle",
        "right_foot": "foot",
    }
    for segment, row in expected.items():
        assert model.masses[SEGMENT_INDEX[segment]] == pytest.approx(table[row].mass_kg)
    for massless in ("neck", "left_clavicle", "right_toes"):
        assert model.masses[SEGMENT_INDEX[massless]] == 0.0


def test_segment_lengths_come_from_the_table(model):
    table = anthropometry.segment_parameters(1.75, 70.0, "male")
    lengths = np.linalg.norm(model.distal_offsets, axis=1)
    assert lengths[SEGMENT_INDEX["left_upper_arm"]] == pytest.approx(table["upper_arm"].length_m)
    assert lengths[SEGMENT_INDEX["right_shank"]] == pytest.approx(table["shank_ankle"].length_m)
    spine = sum(lengths[SEGMENT_INDEX[n]] for n in ("pelvis", "abdomen", "thorax"))
    assert spine == pytest.approx(table["trunk_cervicale"].length_m)
    assert lengths[SEGMENT_INDEX["neck"]] + lengths[SEGMENT_INDEX["head"]] == pytest.approx(
        table["head_cervicale"].length_m
    )


def test_rest_pose_stands_on_the_ground_with_the_height_of_the_body(model):
    state = forward_kinematics(model, model.rest_pose())
    soles = state.positions[SEGMENT_INDEX["left_foot"]] + model.sole_centre_local
    assert soles[2] == pytest.approx(0.0, abs=1e-12)
    vertex = (
        state.positions[SEGMENT_INDEX["head"], 2] + model.distal_offsets[SEGMENT_INDEX["head"], 2]
    )
    # de Leva's segments stacked on the ankle height overshoot the stature by 2.1 %.
    assert vertex == pytest.approx(1.75 * 1.0205, rel=1e-3)
    np.testing.assert_allclose(state.rotations, np.broadcast_to(np.eye(3), state.rotations.shape))


def test_right_side_mirrors_the_left(model):
    for k, name in enumerate(SEGMENT_NAMES):
        if name.startswith("left_"):
            right = SEGMENT_INDEX["right_" + name[5:]]
            np.testing.assert_allclose(model.joint_offsets[right], MIRROR @ model.joint_offsets[k])
            np.testing.assert_allclose(
                model.distal_offsets[right], MIRROR @ model.distal_offsets[k]
            )
    for j, name in enumerate(model.joint_names):
        if name.startswith("left_"):
            mirrored = model.dof_index("right_" + name[5:])
            assert (model.lower[mirrored], model.upper[mirrored]) == (
                model.lower[j],
                model.upper[j],
            )


def test_limits_are_anatomical_and_the_knee_does_not_hyperextend(model):
    rotational = model.lower > -1e8
    assert np.all(model.lower[rotational] < model.upper[rotational])
    assert np.all(np.abs(model.lower[rotational]) <= np.pi)
    assert np.all(np.abs(model.upper[rotational]) <= np.pi)
    for side in ("left", "right"):
        knee = model.dof_index(f"{side}_knee_flexion")
        assert model.lower[knee] == 0.0
        assert model.upper[knee] == pytest.approx(np.radians(150.0))
        elbow = model.dof_index(f"{side}_elbow_flexion")
        assert model.lower[elbow] == 0.0


def test_to_skeleton_gives_the_shared_plain_data(model):
    skeleton = to_skeleton(model, (0.1, 0.2, 0.3))
    assert isinstance(skeleton, Skeleton)
    assert skeleton.segment_names == SEGMENT_NAMES
    assert skeleton.joint_names == model.joint_names
    assert skeleton.distal_offsets.shape == (21, 3)
    np.testing.assert_allclose(skeleton.lengths, np.linalg.norm(skeleton.distal_offsets, axis=1))
    assert np.all(skeleton.radii > 0.0)
    assert skeleton.colour == (0.1, 0.2, 0.3)
    assert (skeleton.height_m, skeleton.mass_kg) == (1.75, 70.0)


def test_taller_body_scales_every_length():
    small, tall = build_model(1.60, 60.0), build_model(1.92, 90.0)
    np.testing.assert_allclose(tall.distal_offsets, small.distal_offsets * 1.92 / 1.60)
    np.testing.assert_allclose(tall.masses, small.masses * 90.0 / 60.0)


def test_unknown_joint_name_is_rejected(model):
    with pytest.raises(ValueError) as error:
        model.dof_index("left_tail")
    assert str(error.value) == "name: expected one of the joint names, got 'left_tail'"


def test_measured_torso_length_scales_trunk_and_neck_only():
    base = build_model(1.66, 60.0)
    fitted = build_model(1.66, 60.0, torso_length_m=0.474)
    head = SEGMENT_INDEX["head"]
    state = forward_kinematics(fitted, fitted.rest_pose())
    assert np.linalg.norm(state.positions[head] - state.positions[0]) == pytest.approx(0.474)
    np.testing.assert_allclose(fitted.masses, base.masses)
    for name in ("left_upper_arm", "right_thigh", "head"):
        np.testing.assert_allclose(
            fitted.distal_offsets[SEGMENT_INDEX[name]], base.distal_offsets[SEGMENT_INDEX[name]]
        )
    with pytest.raises(ValueError) as error:
        build_model(1.66, 60.0, torso_length_m=0.1)
    assert str(error.value).startswith("torso_length_m: expected ")
    assert str(error.value).endswith("m for a 1.66 m body, got 0.1")
