import math

import numpy as np
import pytest
from avatar_factory import make_skeleton, make_state
from hypothesis import given, settings
from hypothesis import strategies as st

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec
from footfall.state import FOOT_NAMES, METHODS, PLAN_STATUSES, SceneState


def assert_states_equal(a, b):
    assert a.user == b.user and a.session_id == b.session_id and a.sequence == b.sequence
    assert a.tracking_time_s == b.tracking_time_s and a.send_time_s == b.send_time_s
    assert a.method == b.method
    for name in (
        "root_position",
        "root_orientation",
        "joint_angles",
        "segment_positions",
        "segment_orientations",
        "com_tracked",
        "com_body",
        "zmp",
        "support_polygon",
    ):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
        assert getattr(a, name).shape == getattr(b, name).shape, name
    for foot_a, foot_b in zip(a.feet, b.feet, strict=True):
        np.testing.assert_array_equal(foot_a.position, foot_b.position)
        assert (foot_a.yaw, foot_a.in_contact, foot_a.roll_rad) == (
            foot_b.yaw, foot_b.in_contact, foot_b.roll_rad
        )
    pa, pb_ = a.plan, b.plan
    assert (pa.status, pa.swing_foot, pa.duration_s, pa.alpha, pa.omega_i, pa.region_index) == (
        pb_.status,
        pb_.swing_foot,
        pb_.duration_s,
        pb_.alpha,
        pb_.omega_i,
        pb_.region_index,
    )
    np.testing.assert_array_equal(pa.landing, pb_.landing)
    assert a.metrics == b.metrics


def assert_skeletons_equal(a, b):
    assert a.segment_names == b.segment_names and a.parents == b.parents
    assert a.joint_names == b.joint_names
    assert (a.height_m, a.mass_kg, a.colour) == (b.height_m, b.mass_kg, b.colour)
    for name in ("distal_offsets", "radii", "lengths", "masses"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def roundtrip_state(state):
    encoded = codec.state_to_proto(state).SerializeToString()
    return codec.state_from_proto(pb.AvatarState.FromString(encoded))


@settings(max_examples=40, derandomize=True, deadline=None)
@given(
    sequence=st.integers(0, 2**63),
    seed=st.integers(0, 1000),
    method=st.sampled_from(METHODS),
    status=st.sampled_from(PLAN_STATUSES),
    swing=st.sampled_from(("", *FOOT_NAMES)),
    duration=st.floats(0, 10) | st.just(math.inf),
)
def test_state_roundtrip_is_exact(sequence, seed, method, status, swing, duration):
    import dataclasses

    state = make_state("bob", sequence % 10_000, seed=seed)
    plan = dataclasses.replace(state.plan, status=status, swing_foot=swing, duration_s=duration)
    state = dataclasses.replace(state, sequence=sequence, method=method, plan=plan)
    assert_states_equal(roundtrip_state(state), state)


def test_skeleton_roundtrip_is_exact_and_tagged():
    skeleton = make_skeleton(1.6, colour=(0.1, 0.2, 0.3))
    message = codec.skeleton_to_proto(skeleton, "carol", "s1")
    assert (message.user, message.session_id) == ("carol", "s1")
    back = codec.skeleton_from_proto(pb.Skeleton.FromString(message.SerializeToString()))
    assert_skeletons_equal(back, skeleton)


def test_scene_roundtrip_keeps_avatars_skeletons_and_removals():
    skeleton = make_skeleton()
    states = {user: make_state(user, 5, session_id=f"s-{user}") for user in ("a", "b")}
    scene = SceneState(
        server_time_s=12.5,
        sequence=7,
        avatars=states,
        skeletons={"a": skeleton, "b": skeleton},
        removed=("c",),
    )
    message = codec.scene_to_proto(scene)
    assert message.keyframe and message.kind == pb.SCENE_KIND_FULL
    back = codec.scene_from_proto(pb.SceneState.FromString(message.SerializeToString()))
    assert (back.server_time_s, back.sequence, back.removed) == (12.5, 7, ("c",))
    assert sorted(back.avatars) == ["a", "b"] and sorted(back.skeletons) == ["a", "b"]
    for user in states:
        assert_states_equal(back.avatars[user], states[user])
        assert_skeletons_equal(back.skeletons[user], skeleton)


def test_scene_without_skeletons_uses_the_known_ones():
    skeleton = make_skeleton()
    scene = SceneState(0.0, 1, {"a": make_state("a")}, {"a": skeleton})
    message = codec.scene_to_proto(scene, include_skeletons=False)
    assert not message.skeletons and not message.keyframe
    assert codec.scene_from_proto(message).skeletons == {}
    assert codec.scene_from_proto(message, {"a": skeleton, "zed": skeleton}).skeletons == {
        "a": skeleton
    }


def test_unknown_method_is_refused_when_encoding():
    import dataclasses

    state = dataclasses.replace(make_state(), method="walking")
    with pytest.raises(ValueError, match=r"^method: expected one of \['capture-point', 'cps', "):
        codec.state_to_proto(state)


def test_decoding_names_the_field_with_the_wrong_shape():
    message = codec.state_to_proto(make_state())
    del message.root_position[2]
    with pytest.raises(
        ValueError, match=r"^root_position: expected 1-d shape \(3,\) \(-1 = any\), got 2 values$"
    ):
        codec.state_from_proto(message)


def test_decoding_refuses_mismatched_segment_arrays():
    message = codec.state_to_proto(make_state())
    del message.segment_orientations[-4:]
    with pytest.raises(ValueError, match="^segment_orientations: expected 13 segments"):
        codec.state_from_proto(message)


def test_decoding_refuses_unknown_enum_values():
    message = codec.state_to_proto(make_state())
    message.method = 42  # type: ignore[assignment]
    expected = r"^method: expected one of \[1, 2, 3, 4\], got enum value 42$"
    with pytest.raises(ValueError, match=expected):
        codec.state_from_proto(message)


def test_decoding_through_the_view_gives_the_same_state():
    state = make_state("vera", 12, seed=3)
    encoded = codec.state_to_proto(state).SerializeToString()
    through_view = codec.state_from_view(pb.AvatarStateView.FromString(encoded))
    assert_states_equal(through_view, state)
    assert through_view.segment_positions.flags.writeable  # owns its arrays


def test_view_decoding_names_a_partial_double():
    view = pb.AvatarStateView.FromString(codec.state_to_proto(make_state()).SerializeToString())
    view.zmp = view.zmp[:-1]
    with pytest.raises(ValueError, match="^zmp: expected whole doubles, got 23 bytes$"):
        codec.state_from_view(view)
