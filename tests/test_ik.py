import numpy as np
import pytest

from footfall.client.body.ik import DlsSettings, DlsSolver, OrientationTask, PositionTask
from footfall.client.body.kinematics import Kinematics
from footfall.client.body.skeleton import SEGMENT_INDEX, build_model

MODEL = build_model(1.75, 70.0)
KINEMATICS = Kinematics(MODEL)
FREE = np.ones(MODEL.n_dofs, dtype=bool)
FREE[:6] = False
ENDS = ("head", "left_hand", "right_hand", "left_foot", "right_foot")


def random_q(rng, fraction=0.5):
    q = MODEL.rest_pose()
    q[3] = rng.uniform(-np.pi, np.pi)
    middle = 0.5 * (MODEL.upper[6:] + MODEL.lower[6:])
    span = MODEL.upper[6:] - MODEL.lower[6:]
    q[6:] = middle + fraction * span * rng.uniform(-0.5, 0.5, MODEL.n_dofs - 6)
    return q


def tasks_for(q):
    state = KINEMATICS.forward(q)
    positions = [
        PositionTask(SEGMENT_INDEX[name], np.zeros(3), state.positions[SEGMENT_INDEX[name]])
        for name in ENDS
    ]
    orientations = [
        OrientationTask(SEGMENT_INDEX[name], state.rotations[SEGMENT_INDEX[name]], 0.1)
        for name in ENDS
    ]
    return positions, orientations


@pytest.mark.parametrize("seed", range(8))
def test_warm_started_dls_round_trips_random_reachable_poses(seed):
    rng = np.random.default_rng(seed)
    truth = random_q(rng)
    positions, orientations = tasks_for(truth)
    start = MODEL.clip(truth + np.where(FREE, rng.normal(0.0, 0.15, MODEL.n_dofs), 0.0))
    result = DlsSolver(KINEMATICS, FREE).solve(start, positions, orientations)
    assert result.converged
    reached = KINEMATICS.points(
        result.state, np.array([t.segment for t in positions]), np.zeros((len(positions), 3))
    )
    errors = np.linalg.norm(reached - np.array([t.target for t in positions]), axis=1)
    assert errors.max() <= 1e-4
    assert np.all(result.q >= MODEL.lower) and np.all(result.q <= MODEL.upper)


def test_unreachable_targets_leave_a_reported_error_within_the_limits():
    q = MODEL.rest_pose()
    state = KINEMATICS.forward(q)
    far = state.positions[SEGMENT_INDEX["left_hand"]] + np.array([1.0, 1.5, 0.5])
    positions = [PositionTask(SEGMENT_INDEX["left_hand"], np.zeros(3), far)]
    result = DlsSolver(KINEMATICS, FREE, DlsSettings(max_iterations=60)).solve(q, positions)
    assert not result.converged
    assert result.max_error > 0.5
    assert np.all(result.q >= MODEL.lower) and np.all(result.q <= MODEL.upper)
    # The arm points at the target: the error is what remains after full extension.
    reached = result.state.positions[SEGMENT_INDEX["left_hand"]]
    assert np.linalg.norm(far - reached) == pytest.approx(result.max_error)
    start = state.positions[SEGMENT_INDEX["left_hand"]]
    assert np.linalg.norm(far - reached) < np.linalg.norm(far - start)


def test_limits_hold_even_when_the_targets_pull_past_them():
    q = MODEL.rest_pose()
    state = KINEMATICS.forward(q)
    ankle = SEGMENT_INDEX["left_foot"]
    # The left ankle pulled up to the hip: the knee would have to bend beyond 150 degrees.
    target = state.positions[SEGMENT_INDEX["left_thigh"]] + np.array([-0.05, 0.0, -0.02])
    result = DlsSolver(KINEMATICS, FREE).solve(q, [PositionTask(ankle, np.zeros(3), target)])
    knee = MODEL.dof_index("left_knee_flexion")
    assert result.q[knee] <= MODEL.upper[knee]
    assert np.all(result.q >= MODEL.lower) and np.all(result.q <= MODEL.upper)


def test_same_start_same_targets_same_answer():
    rng = np.random.default_rng(11)
    positions, orientations = tasks_for(random_q(rng))
    solver = DlsSolver(KINEMATICS, FREE)
    start = MODEL.rest_pose()
    first = solver.solve(start, positions, orientations)
    second = solver.solve(start, positions, orientations)
    np.testing.assert_array_equal(first.q, second.q)


def test_locked_coordinates_do_not_move():
    rng = np.random.default_rng(2)
    positions, orientations = tasks_for(random_q(rng))
    free = FREE.copy()
    free[MODEL.dof_index("left_elbow_flexion")] = False
    start = MODEL.rest_pose()
    result = DlsSolver(KINEMATICS, free).solve(start, positions, orientations)
    elbow = MODEL.dof_index("left_elbow_flexion")
    assert result.q[elbow] == start[elbow]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"damping": -1.0}, "damping: expected a finite value >= 0, got -1.0"),
        ({"max_iterations": 0}, "max_iterations: expected >= 1, got 0"),
    ],
)
def test_bad_settings_are_rejected(kwargs, message):
    with pytest.raises(ValueError) as error:
        DlsSettings(**kwargs)
    assert str(error.value) == message


def test_bad_start_shape_is_rejected():
    with pytest.raises(ValueError) as error:
        DlsSolver(KINEMATICS).solve(np.zeros(3), [])
    assert str(error.value) == "q0: expected shape (52,), got (3,)"
