from avatar_factory import make_skeleton, make_state

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec
from footfall.server.assembly import SceneAssembler
from footfall.state import SceneState


def full(sequence, users, skeleton_users=(), removed=()):
    skeleton = make_skeleton()
    scene = SceneState(
        float(sequence),
        sequence,
        {u: make_state(u, sequence, session_id=f"s-{u}") for u in users},
        {u: skeleton for u in skeleton_users},
        tuple(removed),
    )
    message = codec.scene_to_proto(scene, include_skeletons=False)
    for user in skeleton_users:
        codec.skeleton_to_proto(skeleton, user, f"s-{user}", message.skeletons.add())
    return message


def update(states):
    message = pb.SceneState(kind=pb.SCENE_KIND_UPDATE)
    for user, sequence in states:
        codec.state_to_proto(
            make_state(user, sequence, session_id=f"s-{user}"), message.avatars.add()
        )
    return message


def test_nothing_before_the_first_full_scene():
    assembler = SceneAssembler()
    assembler.add(update([("a", 1)]))
    assert assembler.scene() is None


def test_skeletons_are_kept_across_scenes_and_updates_bring_newer_states():
    assembler = SceneAssembler()
    assembler.add(full(1, ["a"], ["a"]))
    assembler.add(full(2, ["a", "b"], ["b"]))
    assembler.add(update([("a", 7), ("a", 8)]))
    scene = assembler.scene()
    assert sorted(scene.avatars) == ["a", "b"] and sorted(scene.skeletons) == ["a", "b"]
    assert scene.avatars["a"].sequence == 8 and scene.sequence == 2


def test_avatars_without_a_known_skeleton_are_held_back():
    assembler = SceneAssembler()
    assembler.add(full(1, ["a", "b"], ["a"]))
    assert sorted(assembler.scene().avatars) == ["a"]


def test_removals_come_from_the_server_and_from_absence():
    assembler = SceneAssembler()
    assembler.add(full(1, ["a", "b", "c"], ["a", "b", "c"]))
    assert assembler.scene().removed == ()
    assembler.add(full(2, ["b"], (), removed=["a"]))  # c vanished without a notice
    scene = assembler.scene()
    assert sorted(scene.removed) == ["a", "c"] and list(scene.avatars) == ["b"]
    assert assembler.scene().removed == ()


def test_decoded_states_are_reused_when_unchanged():
    assembler = SceneAssembler()
    assembler.add(full(1, ["a"], ["a"]))
    first = assembler.scene().avatars["a"]
    assembler.add(full(1, ["a"]))
    assert assembler.scene().avatars["a"] is first
