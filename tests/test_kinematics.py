import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.client.body import kinematics as kinematics_module
from footfall.client.body.kinematics import KINEMATICS_COMPILED, Kinematics, forward_kinematics
from footfall.client.body.rotations import axis_rotation
from footfall.client.body.skeleton import SEGMENT_INDEX, build_model

MODEL = build_model(1.75, 70.0)
KINEMATICS = Kinematics(MODEL)


def reference_forward(model, q):
    """Segment-by-segment forward kinematics written independently of the vectorized one."""
    rotations, positions = [], []
    for k in range(model.n_segments):
        local = np.eye(3)
        for slot in range(3):
            dof = model.slot_dof[k, slot]
            if dof >= 0:
                local = local @ axis_rotation(
                    int(model.slot_axis[k, slot]), model.slot_sign[k, slot] * q[dof]
                )
        parent = model.parents[k]
        if parent < 0:
            rotations.append(local)
            positions.append(q[:3].copy())
        else:
            rotations.append(rotations[parent] @ local)
            positions.append(positions[parent] + rotations[parent] @ model.joint_offsets[k])
    return np.array(rotations), np.array(positions)


def random_q(rng, fraction=1.0):
    q = MODEL.rest_pose()
    q[:3] += rng.normal(0.0, 0.5, 3)
    q[3:6] = rng.uniform(-np.pi, np.pi, 3) * np.array([1.0, 0.4, 0.4])
    span = MODEL.upper[6:] - MODEL.lower[6:]
    middle = 0.5 * (MODEL.upper[6:] + MODEL.lower[6:])
    q[6:] = middle + fraction * span * rng.uniform(-0.5, 0.5, MODEL.n_dofs - 6)
    return q


@settings(max_examples=25, derandomize=True, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_vectorized_fk_matches_segment_by_segment_fk(seed):
    q = random_q(np.random.default_rng(seed))
    state = KINEMATICS.forward(q)
    rotations, positions = reference_forward(MODEL, q)
    np.testing.assert_allclose(state.rotations, rotations, atol=1e-12)
    np.testing.assert_allclose(state.positions, positions, atol=1e-12)


def single_joint(name, degrees):
    q = MODEL.rest_pose()
    q[MODEL.dof_index(name)] = np.radians(degrees)
    state = KINEMATICS.forward(q)
    return state, KINEMATICS.distal_points(state)


@pytest.mark.parametrize("side, sign", [("left", 1.0), ("right", -1.0)])
def test_positive_angles_are_the_same_anatomical_motion_on_both_sides(side, sign):
    index = SEGMENT_INDEX
    # Knee flexion: the ankle goes back; hip flexion: the knee goes forward.
    state, distal = single_joint(f"{side}_knee_flexion", 90.0)
    assert distal[index[f"{side}_shank"]][0] < -0.3
    state, distal = single_joint(f"{side}_hip_flexion", 90.0)
    assert distal[index[f"{side}_thigh"]][0] > 0.3
    # Hip abduction: the knee goes outward.
    state, distal = single_joint(f"{side}_hip_abduction", 30.0)
    thigh = index[f"{side}_thigh"]
    assert sign * (distal[thigh][1] - state.positions[thigh][1]) > 0.1
    # Elbow flexion (palms-down T-pose): the wrist comes forward.
    state, _ = single_joint(f"{side}_elbow_flexion", 90.0)
    assert state.positions[index[f"{side}_hand"]][0] > 0.2
    # Shoulder abduction: the arm goes up; clavicle elevation: the shoulder goes up.
    state, _ = single_joint(f"{side}_shoulder_abduction", 60.0)
    assert state.positions[index[f"{side}_hand"]][2] > 1.8
    state, _ = single_joint(f"{side}_clavicle_elevation", 20.0)
    assert state.positions[index[f"{side}_upper_arm"]][2] > 1.5
    # Ankle dorsiflexion: the toes go up.
    state, distal = single_joint(f"{side}_ankle_dorsiflexion", 20.0)
    assert distal[index[f"{side}_foot"]][2] > 0.03
    # Forearm supination turns the palm up: the hand's dorsal axis (z) goes down.
    state, _ = single_joint(f"{side}_forearm_supination", 180.0)
    assert state.rotations[index[f"{side}_hand"]][2, 2] == pytest.approx(-1.0)


def test_mirrored_angles_give_a_mirror_image_body():
    rng = np.random.default_rng(3)
    q = random_q(rng)
    q[:6] = MODEL.rest_pose()[:6]
    for j, name in enumerate(MODEL.joint_names):
        if name.startswith("left_"):
            q[MODEL.dof_index("right_" + name[5:])] = q[j]
        elif name.split("_")[-1] in ("bending", "rotation") and not name.startswith("right_"):
            q[j] = 0.0  # midline joints: no lateral bending or twist
    state = KINEMATICS.forward(q)
    for k, name in enumerate(MODEL.segment_names):
        if name.startswith("left_"):
            right = SEGMENT_INDEX["right_" + name[5:]]
            mirrored = state.positions[k] * np.array([1.0, -1.0, 1.0])
            np.testing.assert_allclose(state.positions[right], mirrored, atol=1e-12)


@settings(max_examples=10, derandomize=True, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_joint_axes_give_the_finite_difference_jacobian(seed):
    from footfall.client.body.ik import DlsSolver

    rng = np.random.default_rng(seed)
    q = random_q(rng, 0.8)
    solver = DlsSolver(KINEMATICS)
    segments = np.array([SEGMENT_INDEX[n] for n in ("head", "left_hand", "right_foot")])
    local = rng.normal(0.0, 0.1, (3, 3))
    state = KINEMATICS.forward(q)
    linear, angular = solver.jacobians(state, segments, KINEMATICS.points(state, segments, local))
    step = 1e-6
    for j in range(MODEL.n_dofs):
        plus, minus = q.copy(), q.copy()
        plus[j] += step
        minus[j] -= step
        state_plus, state_minus = KINEMATICS.forward(plus), KINEMATICS.forward(minus)
        numeric = (
            KINEMATICS.points(state_plus, segments, local)
            - KINEMATICS.points(state_minus, segments, local)
        ) / (2 * step)
        np.testing.assert_allclose(linear[:, :, j], numeric, atol=1e-6)
        rotation_rate = (
            (state_plus.rotations[segments] - state_minus.rotations[segments])
            / (2 * step)
            @ np.swapaxes(state.rotations[segments], 1, 2)
        )
        omega = np.stack(
            [rotation_rate[:, 2, 1], rotation_rate[:, 0, 2], rotation_rate[:, 1, 0]], axis=1
        )
        np.testing.assert_allclose(angular[:, :, j], omega, atol=1e-6)


def reference_segment_coms(seed: int):
    """A random pose's kinematic state and its segment CoMs from ``reference_forward``."""
    q = random_q(np.random.default_rng(seed))
    rotations, positions = reference_forward(MODEL, q)
    return KINEMATICS.forward(q), positions + np.einsum("kij,kj->ki", rotations, MODEL.com_local)


def test_whole_body_com_is_the_mass_weighted_mean_of_segment_coms():
    state, coms = reference_segment_coms(7)
    expected = (MODEL.masses[:, None] * coms).sum(axis=0) / MODEL.masses.sum()
    np.testing.assert_allclose(KINEMATICS.com(state), expected, atol=1e-12)


def test_upper_body_com_leaves_out_the_legs():
    state, coms = reference_segment_coms(8)
    upper = [SEGMENT_INDEX[name] for name in (
        "pelvis", "abdomen", "thorax", "neck", "head",
        "left_clavicle", "left_upper_arm", "left_forearm", "left_hand",
        "right_clavicle", "right_upper_arm", "right_forearm", "right_hand",
    )]
    masses = MODEL.masses[upper]
    expected = (masses[:, None] * coms[upper]).sum(axis=0) / masses.sum()
    whole, upper_body = KINEMATICS.coms(state)
    np.testing.assert_allclose(upper_body, expected, atol=1e-12)
    np.testing.assert_allclose(whole, KINEMATICS.com(state), atol=1e-12)
    assert 0.55 < masses.sum() / MODEL.masses.sum() < 0.7  # about two thirds


def test_standing_com_is_above_the_feet_at_about_55_percent_of_height():
    state = KINEMATICS.forward(MODEL.rest_pose())
    com = KINEMATICS.com(state)
    assert abs(com[1]) < 1e-12
    assert abs(com[0]) < 0.03
    assert 0.53 * 1.75 < com[2] < 0.60 * 1.75


def test_bad_q_shape_is_rejected():
    with pytest.raises(ValueError) as error:
        forward_kinematics(MODEL, np.zeros(5))
    assert str(error.value) == "q: expected shape (52,), got (5,)"


STATE_FIELDS = ("rotations", "positions", "first_local", "first_two_local")
needs_kernel = pytest.mark.skipif(
    not KINEMATICS_COMPILED, reason="client/body/_kinematics.c is not built"
)


@needs_kernel
@pytest.mark.parametrize("fraction", [0.3, 1.0, 3.0])
def test_compiled_forward_gives_the_numpy_twin_s_state(fraction):
    # fraction 3.0 goes past the joint limits: the twins must agree on any angles
    for seed in range(300):
        q = random_q(np.random.default_rng(seed), fraction)
        compiled = KINEMATICS.forward(q)
        twin = KINEMATICS._forward_numpy(q)
        for name in STATE_FIELDS:
            got, expected = getattr(compiled, name), getattr(twin, name)
            assert got.shape == expected.shape, name
            np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-12, err_msg=name)


@needs_kernel
def test_compiled_forward_matches_segment_by_segment_fk():
    q = random_q(np.random.default_rng(12))
    state = KINEMATICS.forward(q)
    rotations, positions = reference_forward(MODEL, q)
    np.testing.assert_allclose(state.rotations, rotations, atol=1e-12)
    np.testing.assert_allclose(state.positions, positions, atol=1e-12)


@needs_kernel
def test_compiled_forward_returns_fresh_arrays():
    # the IK keeps earlier states while it tries candidates
    rest = KINEMATICS.forward(MODEL.rest_pose())
    kept = rest.positions.copy()
    KINEMATICS.forward(random_q(np.random.default_rng(4)))
    np.testing.assert_array_equal(rest.positions, kept)


def test_forward_rejects_a_q_of_the_wrong_shape():
    for bad in (np.zeros(51), np.zeros((52, 1)), np.zeros(0)):
        with pytest.raises(ValueError) as error:
            KINEMATICS.forward(bad)
        assert str(error.value) == f"q: expected shape (52,), got {bad.shape}"


def test_numpy_forward_is_used_without_the_kernel(monkeypatch):
    q = random_q(np.random.default_rng(5))
    monkeypatch.setattr(kinematics_module, "_kernel", None)
    state = KINEMATICS.forward(q)
    twin = KINEMATICS._forward_numpy(q)
    for name in STATE_FIELDS:
        np.testing.assert_array_equal(getattr(state, name), getattr(twin, name))


def _kernel_arguments(**changes):
    """Arguments of ``_kinematics.forward`` for the test model, some replaced."""
    n = MODEL.n_segments
    arguments = {
        "q": MODEL.rest_pose(),
        "parents": MODEL.parents.astype(np.int64),
        "slot_dof": MODEL.slot_dof.astype(np.int64),
        "slot_axis": MODEL.slot_axis.astype(np.int64),
        "slot_sign": MODEL.slot_sign.astype(float),
        "joint_offsets": MODEL.joint_offsets.astype(float),
        "rotations_out": np.empty((n, 3, 3)),
        "positions_out": np.empty((n, 3)),
        "first_out": np.empty((n, 3, 3)),
        "first_two_out": np.empty((n, 3, 3)),
    }
    arguments.update(changes)
    return list(arguments.values())


def _bad_parents():
    parents = MODEL.parents.astype(np.int64)
    parents[5] = 7
    return parents


def _bad_dofs():
    dofs = MODEL.slot_dof.astype(np.int64)
    dofs[2, 1] = 52
    return dofs


@needs_kernel
@pytest.mark.parametrize(
    "changes, message",
    [
        ({"q": np.zeros(52, dtype=np.float32)}, "q: expected float64 values, got format 'f'"),
        ({"q": np.zeros((52, 2))[:, 0]}, "q: expected a C-contiguous float64 array, got "
         "numpy.ndarray"),
        ({"q": [0.0] * 52}, "q: expected a C-contiguous float64 array, got list"),
        ({"parents": MODEL.parents.astype(np.int32)}, "parents: expected int64 values, got "
         "format 'i'"),
        ({"slot_dof": np.zeros((20, 3), dtype=np.int64)}, "slot_dof: expected 63 int64 values, "
         "got 60"),
        ({"joint_offsets": np.zeros((21, 2))}, "joint_offsets: expected 63 float64 values, "
         "got 42"),
        ({"rotations_out": np.empty((21, 3))}, "rotations_out: expected 189 float64 values, "
         "got 63"),
        ({"positions_out": np.empty((21, 3)).T}, "positions_out: expected a writable "
         "C-contiguous float64 array, got numpy.ndarray"),
        ({"first_out": bytes(189 * 8)}, "first_out: expected a writable C-contiguous float64 "
         "array, got bytes"),
        ({"parents": _bad_parents()}, "parents: expected -1 for segment 0 and 0 <= parents[k] "
         "< k for the others, got parents[5] = 7"),
        ({"slot_dof": _bad_dofs()}, "slot_dof: expected -1 or an index into q (< 52), got 52 "
         "at [2, 1]"),
        ({"slot_axis": np.full((21, 3), 3, dtype=np.int64)}, "slot_axis: expected 0, 1 or 2, "
         "got 3 at [0, 0]"),
        ({"q": np.zeros(2)}, "q: expected at least 3 values (the root position), got 2"),
        ({"parents": np.zeros(0, dtype=np.int64), "slot_dof": np.zeros(0, dtype=np.int64),
          "slot_axis": np.zeros(0, dtype=np.int64), "slot_sign": np.zeros(0),
          "joint_offsets": np.zeros(0), "rotations_out": np.zeros(0),
          "positions_out": np.zeros(0), "first_out": np.zeros(0),
          "first_two_out": np.zeros(0)}, "parents: expected at least one segment, got 0"),
    ],
)
def test_compiled_forward_rejects_bad_buffers(changes, message):
    from footfall.client.body import _kinematics

    with pytest.raises(ValueError) as error:
        _kinematics.forward(*_kernel_arguments(**changes))
    assert str(error.value) == message
