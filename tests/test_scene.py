import pytest
from avatar_factory import make_skeleton, make_state

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec
from footfall.server.scene import Scene, update_scene


def encoded_state(user="a", sequence=0, session="s-a"):
    return codec.state_to_proto(make_state(user, sequence, session_id=session)).SerializeToString()


def encoded_skeleton(user="a", session="s-a"):
    return codec.skeleton_to_proto(make_skeleton(), user, session).SerializeToString()


def join(scene, user="a", session="s-a", now=0.0):
    avatar = scene.claim(user, session, b"id-" + user.encode(), now)
    scene.accept_skeleton(avatar, encoded_skeleton(user, session), 13, 36, now)
    assert scene.accept_state(avatar, 0, encoded_state(user, 0, session), now)
    return avatar


def decode(data):
    return pb.SceneState.FromString(data)


def test_full_scene_carries_new_skeletons_once_then_only_on_keyframes():
    scene = Scene(timeout_s=1.0)
    join(scene, "a")
    first = decode(scene.full_scene(10.0, 1, keyframe=False))
    assert [s.user for s in first.avatars] == ["a"]
    assert [s.user for s in first.skeletons] == ["a"] and not first.keyframe
    second = decode(scene.full_scene(10.1, 2, keyframe=False))
    assert len(second.avatars) == 1 and len(second.skeletons) == 0
    third = decode(scene.full_scene(10.2, 3, keyframe=True))
    assert len(third.skeletons) == 1 and third.keyframe and third.kind == pb.SCENE_KIND_FULL


def test_skeleton_waits_for_the_first_state_before_being_announced():
    scene = Scene()
    avatar = scene.claim("a", "s-a", b"x", 0.0)
    scene.accept_skeleton(avatar, encoded_skeleton(), 13, 36, 0.0)
    assert len(decode(scene.full_scene(0.0, 1, False)).avatars) == 0
    scene.accept_state(avatar, 0, encoded_state(), 0.1)
    later = decode(scene.full_scene(0.1, 2, False))
    assert [s.user for s in later.skeletons] == ["a"]


def test_avatar_without_skeleton_is_not_shown_and_skeleton_is_requested_rate_limited():
    scene = Scene(skeleton_request_interval_s=0.25)
    avatar = scene.claim("a", "s-a", b"x", 0.0)
    scene.accept_state(avatar, 0, encoded_state(), 0.0)
    assert len(decode(scene.full_scene(0.0, 1, True)).avatars) == 0
    assert scene.wants_skeleton(avatar, 0.0) is True
    assert scene.wants_skeleton(avatar, 0.1) is False
    assert scene.wants_skeleton(avatar, 0.3) is True


def test_sequences_must_increase_within_a_session():
    scene = Scene()
    avatar = join(scene)
    assert scene.accept_state(avatar, 5, encoded_state(sequence=5), 0.1)
    assert not scene.accept_state(avatar, 5, encoded_state(sequence=5), 0.2)  # replay
    assert not scene.accept_state(avatar, 3, encoded_state(sequence=3), 0.2)  # out of order
    assert avatar.last_sequence == 5 and avatar.accepted == 2


def test_second_session_cannot_take_a_live_user_but_takes_a_silent_one():
    scene = Scene(timeout_s=1.0)
    join(scene, "a", "first", now=0.0)
    assert scene.claim("a", "second", b"y", 0.5) is None
    taken = scene.claim("a", "second", b"y", 1.6)
    assert taken is not None and taken.session_id == "second"
    assert list(decode(scene.full_scene(1.6, 1, False)).removed) == ["a"]


def test_silent_avatars_expire_and_are_reported_once():
    scene = Scene(timeout_s=1.0)
    join(scene, "a", now=0.0)
    join(scene, "b", "s-b", now=0.9)
    assert scene.expire(1.5) == ["a"]
    full = decode(scene.full_scene(1.5, 1, False))
    assert [s.user for s in full.avatars] == ["b"] and list(full.removed) == ["a"]
    assert list(decode(scene.full_scene(1.6, 2, False)).removed) == []


def test_heartbeat_keeps_an_avatar_alive():
    scene = Scene(timeout_s=1.0)
    avatar = join(scene, now=0.0)
    scene.touch(avatar, 0.8)
    assert scene.expire(1.5) == []


def test_update_batch_keeps_every_state_in_order():
    states = [encoded_state("a", 1), encoded_state("b", 1), encoded_state("a", 2)]
    update = decode(update_scene(3.0, 9, states))
    assert update.kind == pb.SCENE_KIND_UPDATE
    assert [(s.user, s.sequence) for s in update.avatars] == [("a", 1), ("b", 1), ("a", 2)]


def test_timeout_must_be_positive():
    with pytest.raises(ValueError, match="^timeout_s: expected > 0, got 0$"):
        Scene(timeout_s=0)


def test_a_full_scene_refuses_new_users_but_keeps_serving_the_live_ones():
    scene = Scene(max_avatars=2)
    join(scene, "a")
    join(scene, "b", "s-b")
    assert scene.claim("c", "s-c", b"z", 0.0) is None
    assert scene.claim("a", "s-a", b"a2", 0.1) is not None


def test_a_skeleton_of_another_shape_removes_the_avatar_until_a_matching_state():
    scene = Scene()
    avatar = join(scene, "a")
    assert [s.user for s in decode(scene.full_scene(0.0, 1, False)).avatars] == ["a"]
    assert scene.may_update(avatar)
    reshaped = codec.skeleton_to_proto(make_skeleton(height_m=1.6), "a", "s-a").SerializeToString()
    scene.accept_skeleton(avatar, reshaped, 14, 39, 0.1)
    assert not scene.may_update(avatar)  # its states must not go out in updates
    gone = decode(scene.full_scene(0.1, 2, False))
    assert list(gone.avatars) == [] and list(gone.removed) == ["a"]  # viewers are told
    assert scene.accept_state(avatar, 1, encoded_state("a", 1), 0.2)
    back = decode(scene.full_scene(0.2, 3, False))
    assert [s.user for s in back.avatars] == ["a"]
    assert [s.SerializeToString() for s in back.skeletons] == [reshaped]
    assert list(back.removed) == []
    assert scene.may_update(avatar)


def test_a_new_skeleton_of_the_same_shape_keeps_the_avatar_and_is_announced():
    scene = Scene()
    avatar = join(scene, "a")
    scene.full_scene(0.0, 1, False)
    recoloured = codec.skeleton_to_proto(
        make_skeleton(colour=(0.1, 0.9, 0.1)), "a", "s-a"
    ).SerializeToString()
    scene.accept_skeleton(avatar, recoloured, 13, 36, 0.1)
    assert scene.may_update(avatar)  # same shape: the old skeleton still fits its states
    scene_message = decode(scene.full_scene(0.1, 2, False))
    assert [s.user for s in scene_message.avatars] == ["a"] and list(scene_message.removed) == []
    assert [s.SerializeToString() for s in scene_message.skeletons] == [recoloured]
