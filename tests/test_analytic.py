import math

import numpy as np
import pytest

from footfall.client.body import analytic, scalar
from footfall.client.body.analytic import SpineSolver, solve_arm, solve_leg, two_bone
from footfall.client.body.kinematics import Kinematics
from footfall.client.body.skeleton import SEGMENT_INDEX, build_model

MODEL = build_model(1.75, 70.0)
KINEMATICS = Kinematics(MODEL)
INDEX = SEGMENT_INDEX


def dofs(segments):
    flat = np.concatenate([MODEL.slot_dof[INDEX[name]] for name in segments])
    return flat[flat >= 0]


LEG = dofs(("left_thigh", "left_shank", "left_foot"))
ARM = dofs(("left_clavicle", "left_upper_arm", "left_forearm", "left_hand"))


@pytest.mark.parametrize("distance", [0.2, 0.5, 0.8, 1.5])
def test_two_bone_keeps_bone_lengths_and_bends_toward_the_pole(distance):
    root, target = (0.0, 0.0, 1.0), (distance, 0.0, 1.0)
    middle, end, axis, bend = two_bone(root, target, (0.0, 0.0, -1.0), 0.45, 0.4)
    assert scalar.norm(scalar.sub(middle, root)) == pytest.approx(0.45)
    assert scalar.norm(scalar.sub(end, middle)) == pytest.approx(0.4, abs=1e-6)
    assert middle[2] <= 1.0 + 1e-12  # toward the pole
    expected = min(distance, 0.85 * (1 - 1e-9))
    assert scalar.norm(scalar.sub(end, root)) == pytest.approx(expected, abs=1e-6)


def test_flat_foot_is_reached_exactly_and_the_knee_points_forward():
    rest = MODEL.rest_pose()
    pelvis = (0.0, 0.0, float(rest[2]) - 0.15)
    hip = tuple(MODEL.joint_offsets[INDEX["left_thigh"]])
    sole = (0.1, 0.1, 0.0)
    foot = scalar.axis_rotation(2, 0.2)
    angles, (hip_point, knee, ankle) = solve_leg(
        pelvis,
        scalar.IDENTITY,
        hip,
        float(-MODEL.joint_offsets[INDEX["left_shank"], 2]),
        float(-MODEL.joint_offsets[INDEX["left_foot"], 2]),
        tuple(MODEL.sole_centre_local),
        sole,
        foot,
        MODEL.lower[LEG].tolist(),
        MODEL.upper[LEG].tolist(),
    )
    q = rest.copy()
    q[:3] = pelvis
    q[LEG] = angles
    state = KINEMATICS.forward(q)
    reached = KINEMATICS.points(
        state, np.array([INDEX["left_foot"]]), MODEL.sole_centre_local[None]
    )
    np.testing.assert_allclose(reached[0], sole, atol=1e-9)
    np.testing.assert_allclose(
        state.rotations[INDEX["left_foot"]], np.array(foot).reshape(3, 3), atol=1e-9
    )
    assert angles[3] > 0.3  # knee flexion
    assert knee[0] > 0.5 * (hip_point[0] + ankle[0])


def test_swivel_turns_the_knee_outward():
    rest = MODEL.rest_pose()
    common = dict(
        pelvis_position=(0.0, 0.0, float(rest[2]) - 0.15),
        pelvis_rotation=scalar.IDENTITY,
        hip_offset=tuple(MODEL.joint_offsets[INDEX["left_thigh"]]),
        thigh_length=float(-MODEL.joint_offsets[INDEX["left_shank"], 2]),
        shank_length=float(-MODEL.joint_offsets[INDEX["left_foot"], 2]),
        sole_centre_local=tuple(MODEL.sole_centre_local),
        sole_target=(0.0, 0.09, 0.0),
        foot_rotation=scalar.IDENTITY,
        lower=MODEL.lower[LEG].tolist(),
        upper=MODEL.upper[LEG].tolist(),
    )
    _, (_, straight_knee, _) = solve_leg(**common)
    _, (_, turned_knee, _) = solve_leg(**common, swivel=0.4)
    assert turned_knee[1] > straight_knee[1] + 0.02


def test_arm_reaches_wrist_position_and_hand_orientation_exactly():
    rest = MODEL.rest_pose()
    state = KINEMATICS.forward(rest)
    thorax = INDEX["thorax"]
    q = rest.copy()
    truth = {
        "left_shoulder_flexion": 0.8,
        "left_elbow_flexion": 1.2,
        "left_forearm_supination": 0.6,
    }
    for name, value in truth.items():
        q[MODEL.dof_index(name)] = value
    target_state = KINEMATICS.forward(q)
    wrist = tuple(target_state.positions[INDEX["left_hand"]])
    hand = tuple(target_state.rotations[INDEX["left_hand"]].reshape(-1))
    angles, _ = solve_arm(
        tuple(state.positions[thorax]),
        tuple(state.rotations[thorax].reshape(-1)),
        tuple(MODEL.joint_offsets[INDEX["left_clavicle"]]),
        tuple(MODEL.joint_offsets[INDEX["left_upper_arm"]]),
        float(MODEL.joint_offsets[INDEX["left_forearm"], 1]),
        float(MODEL.joint_offsets[INDEX["left_hand"], 1]),
        wrist,
        hand,
        MODEL.lower[ARM].tolist(),
        MODEL.upper[ARM].tolist(),
    )
    solved = rest.copy()
    solved[ARM] = angles
    got = KINEMATICS.forward(solved)
    np.testing.assert_allclose(got.positions[INDEX["left_hand"]], wrist, atol=1e-9)
    np.testing.assert_allclose(
        got.rotations[INDEX["left_hand"]], np.array(hand).reshape(3, 3), atol=1e-9
    )


def test_spine_flexion_shrinks_the_chain_monotonically_and_aims_the_head():
    lengths = [float(MODEL.joint_offsets[INDEX[n], 2]) for n in ("thorax", "neck", "head")]
    spine = SpineSolver(*lengths, max_flexion=math.radians(45.0))
    full = sum(lengths)
    assert spine.flexion_for_distance(full + 0.1) == 0.0
    thetas = [spine.flexion_for_distance(full * f) for f in (0.99, 0.95, 0.9)]
    assert thetas == sorted(thetas)
    lumbar = (0.0, 0.0, 1.0)
    target = (0.15, 0.05, 1.0 + 0.9 * full)
    spine_dofs = dofs(("abdomen", "thorax", "neck", "head"))
    angles, _, _ = spine.solve(
        lumbar,
        scalar.IDENTITY,
        target,
        None,
        0.4,
        MODEL.lower[spine_dofs].tolist(),
        MODEL.upper[spine_dofs].tolist(),
    )
    q = MODEL.rest_pose()
    q[:3] = (0.0, 0.0, 1.0 - MODEL.joint_offsets[INDEX["abdomen"], 2])
    q[spine_dofs] = angles
    head = KINEMATICS.forward(q).positions[INDEX["head"]]
    np.testing.assert_allclose(head, target, atol=1e-6)



def _orthonormal(rows):
    u, _, vt = np.linalg.svd(np.array(rows, dtype=float).reshape(3, 3))
    return tuple((u @ vt).reshape(-1))


@pytest.mark.parametrize("compiled", [False, True])
def test_a_wrist_at_the_shoulder_does_not_send_the_arm_away(monkeypatch, compiled):
    # A hand washing the other shoulder (a 1.91 m body, mirrored right arm): the wrist
    # 8 cm from the shoulder, closer than the elbow's 150 degrees let the arm fold
    # (15.7 cm), so every swivel misses by 7.8 cm. The shoulder limits pass at each;
    # one far swivel clipped them least but put the forearm out straight (elbow 0),
    # 0.61 m from the target, and won while the elbow's clip did not count.
    if compiled and not analytic.ANALYTIC_COMPILED:
        pytest.skip("footfall.client.body._analytic is not built (no compiler)")
    if not compiled:
        monkeypatch.setattr(analytic, "arm_from_pole", analytic.arm_from_pole_python)
    thorax_position = (0.0905, -0.1264, 1.3644)
    thorax = _orthonormal(
        (-0.4235, -0.9022, -0.0819, 0.8936, -0.4308, 0.1259, -0.1489, -0.0198, 0.9887)
    )
    clavicle_offset, clavicle_vector = (0.0, 0.0, 0.2662), (0.0, 0.1914, -0.0785)
    upper_arm_length, forearm_length = 0.3097, 0.2956
    wrist = (-0.0374, -0.1346, 1.5582)
    hand = _orthonormal(
        (-0.0895, 0.6636, -0.7427, -0.3742, -0.7135, -0.5923, -0.923, 0.2249, 0.3122)
    )
    lower = [-0.3491, -0.1745, -1.9199, -1.0472, -1.5708, 0.0, -0.3491, -1.2217, -0.6109]
    upper = [0.4363, 0.6109, 1.9199, 2.3562, 1.5708, 2.618, 2.7925, 1.3963, 0.4363]
    previous = [0.0, 0.0, 0.2726, 1.6549, -0.4767, 2.618, -0.3491, -0.1454, 0.0581]
    angles, swivel = solve_arm(
        thorax_position, thorax, clavicle_offset, clavicle_vector, upper_arm_length,
        forearm_length, wrist, hand, lower, upper, -1.6, previous,
    )
    assert angles[:2] == [0.0, 0.0]  # within reach: the clavicle stays at rest
    shoulder = scalar.add(
        scalar.add(thorax_position, scalar.apply(thorax, clavicle_offset)),
        scalar.apply(thorax, clavicle_vector),
    )
    folded = math.sqrt(
        upper_arm_length**2 + forearm_length**2
        + 2.0 * upper_arm_length * forearm_length * math.cos(upper[5])
    )
    unavoidable = folded - math.dist(shoulder, wrist)
    reached = analytic.arm_wrist(thorax, shoulder, angles[2:], upper_arm_length, forearm_length)
    assert angles[5] == pytest.approx(upper[5])  # folded as far as the elbow goes
    assert math.dist(reached, wrist) < unavoidable + 0.01
    assert swivel < 0.0  # last tick's side



@pytest.mark.parametrize("seed", range(3))
def test_with_no_swivel_inside_the_limits_the_wrist_lands_nearest_its_target(seed):
    # Wrists at 3-20 cm from the shoulder (a hand at the chest or the other shoulder):
    # the folded arm reaches no closer than 14 cm and the shoulder's limits block many
    # swivels. Whatever the search settles on misses by no more than the best swivel
    # it tried (tie tolerance aside); ranked by the limits' clip sums alone, 49 of the
    # 149 arms searched here missed by more, up to 0.21 m more.
    rng = np.random.default_rng(seed)
    state = KINEMATICS.forward(MODEL.rest_pose())
    thorax = INDEX["thorax"]
    thorax_position = tuple(state.positions[thorax])
    thorax_rotation = tuple(state.rotations[thorax].reshape(-1))
    clavicle_offset = tuple(MODEL.joint_offsets[INDEX["left_clavicle"]])
    clavicle_vector = tuple(MODEL.joint_offsets[INDEX["left_upper_arm"]])
    upper_arm_length = float(MODEL.joint_offsets[INDEX["left_forearm"], 1])
    forearm_length = float(MODEL.joint_offsets[INDEX["left_hand"], 1])
    lower, upper = MODEL.lower[ARM].tolist(), MODEL.upper[ARM].tolist()
    shoulder = scalar.add(
        scalar.add(thorax_position, scalar.apply(thorax_rotation, clavicle_offset)),
        scalar.apply(thorax_rotation, clavicle_vector),
    )
    searched = 0
    for _ in range(60):
        direction = rng.normal(size=3)
        wrist = tuple(
            np.asarray(shoulder) + rng.uniform(0.03, 0.2) * direction / np.linalg.norm(direction)
        )
        hand = _rotation(rng)
        previous_swivel = float(rng.choice([-1.0, 1.0]))
        angles, swivel = solve_arm(
            thorax_position, thorax_rotation, clavicle_offset, clavicle_vector,
            upper_arm_length, forearm_length, wrist, hand, lower, upper, previous_swivel,
        )
        reached = analytic.arm_wrist(
            thorax_rotation, shoulder, angles[2:], upper_arm_length, forearm_length
        )
        got = math.dist(reached, wrist)
        axis = scalar.unit(scalar.sub(wrist, shoulder))
        twist = analytic.PREFERRED_SUPINATION_RAD
        hint = scalar.apply(hand, (-math.cos(twist), 0.0, math.sin(twist)))
        pole = scalar.add(
            hint, scalar.scale(scalar.apply(thorax_rotation, (-0.35, 0.35, -1.0)), 0.2)
        )
        misses = []
        fits = False
        for step in (0.0, *analytic.ELBOW_SWIVEL_STEPS_RAD):
            turned = scalar.apply(scalar.axis_angle_rotation(axis, step), pole) if step else pole
            violation, tried = analytic.arm_from_pole(
                thorax_rotation, shoulder, wrist, turned, upper_arm_length, forearm_length,
                hand, lower, upper, None,
            )
            fits = fits or violation <= 1e-9
            misses.append(
                math.dist(
                    analytic.arm_wrist(
                        thorax_rotation, shoulder, tried, upper_arm_length, forearm_length
                    ),
                    wrist,
                )
            )
        if fits:
            continue  # a swivel inside the limits is kept, however far it folds
        searched += 1
        assert angles[:2] == [0.0, 0.0]
        assert got <= min(misses) + analytic.SWIVEL_MISS_TIE_M + 1e-9, (got, misses, swivel)
    assert searched >= 20  # the case is exercised


# -- the compiled twins (client/body/_analytic.c) --------------------------------------------

needs_kernel = pytest.mark.skipif(
    not analytic.ANALYTIC_COMPILED, reason="client/body/_analytic.c is not built (no compiler)"
)


def _rotation(rng):
    return scalar.from_quaternion(*rng.normal(size=4))


def _limits(rng, count, narrow):
    """Joint limits around 0: wide, or narrow enough that the solution is clipped."""
    half = rng.uniform(0.05, 0.4, size=count) if narrow else rng.uniform(1.0, 3.0, size=count)
    centre = rng.uniform(-0.3, 0.3, size=count)
    return (centre - half).tolist(), (centre + half).tolist()


def _leg_arguments(rng):
    lower, upper = _limits(rng, 7, narrow=rng.random() < 0.5)
    pelvis = tuple(rng.normal([0.0, 0.0, 0.9], 0.1))
    reach = rng.uniform(0.2, 1.1)  # out of reach too
    direction = rng.normal(size=3) + [0.0, 0.0, -2.0]
    target = tuple(np.asarray(pelvis) + reach * direction / np.linalg.norm(direction))
    swivel = 0.0 if rng.random() < 0.3 else float(rng.uniform(-1.0, 1.0))
    return (pelvis, _rotation(rng), (0.0, 0.09, -0.05), 0.42, 0.41, (0.06, 0.0, -0.06),
            target, _rotation(rng), lower, upper, swivel)


def _arm_arguments(rng):
    lower, upper = _limits(rng, 9, narrow=rng.random() < 0.5)
    shoulder = tuple(rng.normal([0.0, 0.2, 1.4], 0.05))
    wrist = tuple(np.asarray(shoulder) + rng.normal(size=3) * rng.uniform(0.05, 0.4))
    hand = None if rng.random() < 0.3 else _rotation(rng)
    previous = None if rng.random() < 0.3 else rng.uniform(-2.0, 2.0, size=9).tolist()
    return (_rotation(rng), shoulder, wrist, tuple(rng.normal(size=3)), 0.3, 0.27, hand,
            lower, upper, previous)


@needs_kernel
@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_leg_is_the_python_leg_to_the_last_bit(seed):
    rng = np.random.default_rng(seed)
    for _ in range(250):
        arguments = _leg_arguments(rng)
        assert analytic.solve_leg(*arguments) == analytic.solve_leg_python(*arguments)


@needs_kernel
@pytest.mark.parametrize("seed", range(4))
def test_the_compiled_arm_is_the_python_arm_to_the_last_bit(seed):
    rng = np.random.default_rng(100 + seed)
    for _ in range(250):
        arguments = _arm_arguments(rng)
        assert analytic.arm_from_pole(*arguments) == analytic.arm_from_pole_python(*arguments)


@needs_kernel
def test_a_pole_along_the_chain_and_a_target_on_the_root_match_too():
    rotation = scalar.IDENTITY
    lower, upper = [-3.0] * 9, [3.0] * 9
    for pole, wrist in (((0.0, 0.0, -1.0), (0.0, 0.0, 1.0)), ((1.0, 0.0, 0.0), (0.0, 0.0, 1.4))):
        arguments = (rotation, (0.0, 0.0, 1.4), wrist, pole, 0.3, 0.27, None, lower, upper)
        assert analytic.arm_from_pole(*arguments) == analytic.arm_from_pole_python(*arguments)


@needs_kernel
@pytest.mark.parametrize(
    ("position", "value", "message"),
    [
        (0, (0.0, 0.0), r"^pelvis_position: expected 3 floats, got 2$"),
        (1, None, r"^pelvis_rotation: expected a sequence of 9 floats, got NoneType$"),
        (8, [0.0] * 6 + ["x"], r"^lower: item 6 is not a number \(str\)$"),
    ],
)
def test_the_compiled_leg_names_a_bad_argument(position, value, message):
    arguments = list(_leg_arguments(np.random.default_rng(0)))
    arguments[position] = value
    with pytest.raises(ValueError, match=message):
        analytic.solve_leg(*arguments)


@needs_kernel
def test_a_walking_body_is_the_same_with_either_twin(monkeypatch):
    from footfall.client.avatar import Avatar, AvatarConfig
    from footfall.client.body import body
    from footfall.client.sources import load_recording

    frames = list(load_recording("synthetic:figure8?duration=2").frames())

    def angles():
        avatar = Avatar(AvatarConfig(method="cps"))
        for frame in frames:
            avatar.step(frame)
            yield avatar.last_pose.joint_angles.copy()

    compiled_run = list(angles())
    monkeypatch.setattr(body, "solve_leg", analytic.solve_leg_python)
    monkeypatch.setattr(analytic, "arm_from_pole", analytic.arm_from_pole_python)
    python_run = list(angles())
    assert len(compiled_run) == len(python_run) == len(frames)
    for got, expected in zip(compiled_run, python_run, strict=True):
        np.testing.assert_array_equal(got, expected)
