import logging
import math

import pytest
from avatar_factory import make_skeleton, make_state

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec
from footfall.server.validation import REASONS, RejectionLog, Verdict, as_view, check_skeleton
from footfall.server.validation import check_state as check_view


def check_state(message, *args):
    return check_view(as_view(message), *args)


def state_message():
    return codec.state_to_proto(make_state("alice", 3))


def skeleton_message():
    return codec.skeleton_to_proto(make_skeleton(), "alice", "session-alice")


def test_a_plausible_state_and_skeleton_pass():
    assert check_state(state_message(), 13, 36) is None
    assert check_skeleton(skeleton_message()) is None


def test_captured_plan_with_infinite_duration_passes():
    message = state_message()
    message.plan.duration_s = math.inf
    assert check_state(message) is None


def _set(path, value):
    def mutate(message):
        *parents, leaf = path.split(".")
        target = message
        for name in parents:
            target = getattr(target, name)
        if isinstance(leaf, str) and "[" in leaf:
            name, index = leaf[:-1].split("[")
            getattr(target, name)[int(index)] = value
        else:
            setattr(target, leaf, value)

    return mutate


def _delete(name, count=1):
    def mutate(message):
        del getattr(message, name)[-count:]

    return mutate


STATE_CASES = [
    ("empty user", _set("user", ""), "missing_field"),
    ("empty session", _set("session_id", ""), "missing_field"),
    ("user with newline", _set("user", "a\nb"), "absurd_value"),
    ("very long user", _set("user", "u" * 65), "absurd_value"),
    ("unspecified method", _set("method", 0), "unknown_enum"),
    ("method from the future", _set("method", 99), "unknown_enum"),
    ("plan status from the future", _set("plan.status", 17), "unknown_enum"),
    ("short root position", _delete("root_position"), "bad_shape"),
    ("segment arrays disagree", _delete("segment_orientations", 4), "bad_shape"),
    ("odd polygon", _delete("support_polygon"), "bad_shape"),
    ("NaN segment position", _set("segment_positions[4]", math.nan), "not_finite"),
    ("inf root", _set("root_position[0]", math.inf), "not_finite"),
    ("NaN zmp", _set("zmp[1]", math.nan), "not_finite"),
    ("NaN quaternion", _set("segment_orientations[5]", math.nan), "not_finite"),
    ("NaN joint", _set("joint_angles[0]", math.nan), "not_finite"),
    ("NaN send time", _set("send_time_s", math.nan), "not_finite"),
    ("NaN sample time", _set("sample_time_s", math.nan), "not_finite"),
    ("negative sample time", _set("sample_time_s", -1.0), "absurd_value"),
    ("NaN tracking time", _set("tracking_time_s", math.nan), "not_finite"),
    ("NaN plan duration", _set("plan.duration_s", math.nan), "not_finite"),
    ("NaN foot roll", _set("right_foot.roll", math.nan), "not_finite"),
    ("foot roll 1e9 rad", _set("left_foot.roll", 1e9), "absurd_value"),
    ("NaN metric", lambda m: m.metrics.__setitem__("x", math.nan), "not_finite"),
    ("position 1e6 m away", _set("com_body[2]", 1e6), "absurd_value"),
    ("joint angle 1e9 rad", _set("joint_angles[3]", 1e9), "absurd_value"),
    ("non-unit quaternion", _set("segment_orientations[0]", 0.2), "absurd_value"),
    ("negative send time", _set("send_time_s", -5.0), "absurd_value"),
    ("negative duration", _set("plan.duration_s", -1.0), "absurd_value"),
    (
        "too many metrics",
        lambda m: [m.metrics.__setitem__(f"k{i}", 1.0) for i in range(65)],
        "absurd_value",
    ),
]


@pytest.mark.parametrize(
    ("mutate", "reason"), [c[1:] for c in STATE_CASES], ids=[c[0] for c in STATE_CASES]
)
def test_hostile_states_are_rejected_with_their_reason(mutate, reason):
    message = state_message()
    mutate(message)
    verdict = check_state(message)
    assert verdict is not None and verdict.reason == reason, verdict
    assert reason in REASONS


def test_state_must_match_its_skeleton():
    message = state_message()
    assert check_state(message, 12, 36) == Verdict("bad_shape", "13 segments, the skeleton has 12")
    assert check_state(message, 13, 35) == Verdict(
        "bad_shape", "36 joint angles, the skeleton has 35"
    )


def test_the_failing_field_is_named():
    message = state_message()
    message.zmp[1] = math.nan
    assert check_state(message) == Verdict("not_finite", "zmp holds NaN or infinity")


SKELETON_CASES = [
    ("no user", _set("user", ""), "missing_field"),
    ("two roots", _set("parents[3]", -1), "bad_skeleton"),
    ("parent out of range", _set("parents[3]", 40), "bad_skeleton"),
    ("own parent", _set("parents[3]", 3), "bad_skeleton"),
    ("cycle", lambda m: (m.parents.__setitem__(1, 2), m.parents.__setitem__(2, 1)), "bad_skeleton"),
    ("missing radius", _delete("radii"), "bad_shape"),
    ("NaN offset", _set("distal_offsets[0]", math.nan), "not_finite"),
    ("negative mass", _set("masses[0]", -1.0), "absurd_value"),
    ("giant", _set("height_m", 40.0), "absurd_value"),
    ("NaN height", _set("height_m", math.nan), "absurd_value"),
    ("colour above one", _set("colour[0]", 3.0), "absurd_value"),
]


@pytest.mark.parametrize(
    ("mutate", "reason"), [c[1:] for c in SKELETON_CASES], ids=[c[0] for c in SKELETON_CASES]
)
def test_hostile_skeletons_are_rejected(mutate, reason):
    message = skeleton_message()
    mutate(message)
    verdict = check_skeleton(message)
    assert verdict is not None and verdict.reason == reason, verdict


def test_rejections_are_counted_always_and_logged_once_per_source(caplog):
    log = RejectionLog(logging.getLogger("test.rejections"))
    nan = Verdict("not_finite", "zmp holds NaN or infinity")
    with caplog.at_level(logging.WARNING, logger="test.rejections"):
        assert log.reject("conn a", nan) is True
        assert log.reject("conn a", nan) is False
        assert log.reject("conn b", nan) is True
        assert log.reject("conn a", Verdict("malformed", "x")) is True
    assert log.counts == {"not_finite": 3, "malformed": 1}
    assert len(caplog.records) == 3
    assert caplog.records[0].getMessage() == (
        "rejected not_finite from conn a: zmp holds NaN or infinity "
        "(further 'not_finite' from this source are counted, not logged)"
    )


def test_rejection_memory_is_bounded():
    log = RejectionLog(logging.getLogger("test.bounded"), max_sources=3)
    for index in range(10):
        log.reject(f"conn {index}", Verdict("malformed", "x"))
    assert log.counts["malformed"] == 10
    assert len(log._logged) == 3


def test_parsed_garbage_is_not_a_client_message_kind():
    scene = pb.SceneState(server_time_s=1.0, sequence=3).SerializeToString()
    assert pb.ClientMessage.FromString(scene).WhichOneof("body") is None


def test_numbers_of_a_batch_are_judged_per_state_across_layouts():
    from footfall.server.validation import check_numbers, check_state_structure

    good = state_message()
    nan = state_message()
    nan.segment_positions[7] = math.nan
    small_skeleton_state = codec.state_to_proto(make_state("bob", 1))
    del small_skeleton_state.segment_positions[-3:]
    del small_skeleton_state.segment_orientations[-4:]
    far = state_message()
    far.zmp[0] = 1e9
    tilted = state_message()
    tilted.root_orientation[:] = [2.0, 0.0, 0.0, 0.0]
    items = [
        check_state_structure(as_view(message))
        for message in (good, nan, small_skeleton_state, far, tilted, good)
    ]
    verdicts = check_numbers(items)
    assert [v.reason if v else None for v in verdicts] == [
        None,
        "not_finite",
        None,
        "absurd_value",
        "absurd_value",
        None,
    ]
    assert verdicts[1].detail == "segment_positions holds NaN or infinity"
    assert verdicts[3].detail == "zmp exceeds +-10000"
    assert verdicts[4].detail == "root_orientation exceeds +-1.05"


def _numbers_case(name):
    """One state with one thing wrong with its numbers (or nothing), as StateNumbers."""
    from footfall.server.validation import check_state_structure

    message = state_message()
    if name == "nan position":
        message.segment_positions[4] = math.nan
    elif name == "inf angle":
        message.joint_angles[2] = -math.inf
    elif name == "nan angle":
        message.joint_angles[0] = math.nan
    elif name == "far landing":
        message.plan.landing[1] = 2e4
    elif name == "angle too big":
        message.joint_angles[-1] = 101.0
    elif name == "long quaternion":
        message.segment_orientations[0:4] = [1.2, 0.0, 0.0, 0.0]
    elif name == "short quaternion":
        message.segment_orientations[-4:] = [0.5, 0.0, 0.0, 0.0]
    elif name == "nan quaternion":
        message.root_orientation[1] = math.nan
    elif name == "no joints":
        del message.joint_angles[:]
    elif name == "bigger polygon":
        message.support_polygon.extend([0.3, 0.3, 0.2, 0.4])
    elif name == "at the bounds":
        message.zmp[:] = [10_000.0, -10_000.0, 0.0]
        message.joint_angles[0] = 100.0
        message.root_orientation[:] = [1.05, 0.0, 0.0, 0.0]
    result = check_state_structure(as_view(message))
    assert not isinstance(result, Verdict), name
    return result


NUMBERS_CASES = [
    "good",
    "nan position",
    "inf angle",
    "nan angle",
    "far landing",
    "angle too big",
    "long quaternion",
    "short quaternion",
    "nan quaternion",
    "no joints",
    "bigger polygon",
    "at the bounds",
]


def test_a_batch_gets_the_verdicts_its_states_get_one_by_one():
    # check_numbers first judges a whole batch at once and looks state by state
    # only when something failed: every mix must give the one-by-one verdicts
    import random

    from footfall.server.validation import check_numbers

    items = {name: _numbers_case(name) for name in NUMBERS_CASES}
    alone = {name: check_numbers([item])[0] for name, item in items.items()}
    assert [name for name, verdict in alone.items() if verdict is None] == [
        "good",
        "no joints",
        "bigger polygon",
        "at the bounds",
    ]
    rng = random.Random(7)
    for _ in range(200):
        names = rng.choices(NUMBERS_CASES, k=rng.randint(1, 12))
        verdicts = check_numbers([items[name] for name in names])
        assert verdicts == [alone[name] for name in names], names


def test_an_all_good_batch_of_mixed_layouts_passes_whole():
    from footfall.server.validation import check_numbers

    names = ["good", "no joints", "bigger polygon", "at the bounds", "good"]
    assert check_numbers([_numbers_case(name) for name in names]) == [None] * 5
    assert check_numbers([]) == []
