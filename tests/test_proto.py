import importlib.util
import re
from pathlib import Path

import pytest

from footfall.proto.footfall.v1 import footfall_pb2 as pb

PROTO_DIR = Path(__file__).resolve().parents[1] / "proto"


def _version_free(text: str) -> str:
    # The protoc version shows up in a comment and in the runtime check only.
    text = re.sub(r"# Protobuf Python Version: .*", "", text)
    return re.sub(r"ValidateProtobufRuntimeVersion\([^)]*\)", "", text)


@pytest.mark.skipif(importlib.util.find_spec("grpc_tools") is None, reason="needs grpcio-tools")
def test_regenerating_changes_nothing(tmp_path):
    from footfall.proto import generate

    (tmp_path / "footfall" / "v1").mkdir(parents=True)
    written = generate.generate(tmp_path)
    for path in written:
        committed = PROTO_DIR / path.relative_to(tmp_path)
        fresh, stored = path.read_text(), committed.read_text()
        versions = {re.search(r"Protobuf Python Version: (\S+)", text) for text in (fresh, stored)}
        if len({match.group(1) if match else None for match in versions}) > 1:
            pytest.skip("another protoc version: the descriptor test below still compares")
        assert _version_free(fresh) == _version_free(stored), (
            f"{committed} is stale: run python -m footfall.proto.generate"
        )


@pytest.mark.skipif(importlib.util.find_spec("grpc_tools") is None, reason="needs grpcio-tools")
def test_generated_descriptor_matches_the_proto_source(tmp_path):
    from google.protobuf import descriptor_pb2
    from grpc_tools import protoc

    out = tmp_path / "set.pb"
    assert (
        protoc.main(
            [
                "protoc",
                f"-I{PROTO_DIR}",
                f"--descriptor_set_out={out}",
                str(PROTO_DIR / "footfall" / "v1" / "footfall.proto"),
            ]
        )
        == 0
    )
    fresh = descriptor_pb2.FileDescriptorSet.FromString(out.read_bytes()).file[0]
    for message in fresh.message_type:  # protoc adds json names; gencode leaves them out
        for nested in (message, *message.nested_type):
            for field in nested.field:
                field.ClearField("json_name")
    stored = descriptor_pb2.FileDescriptorProto.FromString(pb.DESCRIPTOR.serialized_pb)
    assert fresh == stored


def test_package_and_import_path_do_not_collide_with_the_cli():
    assert pb.DESCRIPTOR.package == "footfall.v1"
    assert pb.DESCRIPTOR.name == "footfall/v1/footfall.proto"
    import footfall.cli  # the CLI package still imports beside the generated code

    assert hasattr(footfall.cli, "COMMANDS")


def test_field_numbers_are_unique_and_enums_start_unspecified():
    for message in pb.DESCRIPTOR.message_types_by_name.values():
        numbers = [field.number for field in message.fields]
        assert len(numbers) == len(set(numbers)), message.name
    for enum in pb.DESCRIPTOR.enum_types_by_name.values():
        assert enum.values_by_number[0].name.endswith("UNSPECIFIED"), enum.name


def test_unknown_fields_from_a_newer_schema_survive_parsing():
    # Evolution: a v1 reader skips fields a later v1 writer added.
    state = pb.AvatarState(user="alice", sequence=3)
    extra = state.SerializeToString() + bytes([0xA8, 0x1F, 0x07])  # field 501, varint 7
    parsed = pb.AvatarState.FromString(extra)
    assert (parsed.user, parsed.sequence) == ("alice", 3)


VIEWS = {
    "AvatarStateView": "AvatarState",
    "FootStateView": "FootState",
    "StepPlanView": "StepPlan",
    "ClientMessageView": "ClientMessage",
    "SceneStateView": "SceneState",
    "MetricView": "MetricsEntry",
}


@pytest.mark.parametrize(("view_name", "message_name"), sorted(VIEWS.items()))
def test_views_stay_wire_compatible_with_the_messages_they_view(view_name, message_name):
    from google.protobuf.descriptor import FieldDescriptor as F

    view = pb.DESCRIPTOR.message_types_by_name[view_name]
    if message_name == "MetricsEntry":
        message = pb.AvatarState.DESCRIPTOR.nested_types_by_name[message_name]
    else:
        message = pb.DESCRIPTOR.message_types_by_name[message_name]
    assert [(f.number, f.name) for f in view.fields] == [(f.number, f.name) for f in message.fields]
    for mine, theirs in zip(view.fields, message.fields, strict=True):
        if theirs.type == F.TYPE_DOUBLE and theirs.is_repeated:
            assert mine.type == F.TYPE_BYTES and not mine.is_repeated, mine.name
        elif theirs.type == F.TYPE_MESSAGE:
            assert mine.type == F.TYPE_MESSAGE
            inner = mine.message_type.name
            assert inner == theirs.message_type.name or VIEWS.get(inner) == theirs.message_type.name
        else:
            assert (mine.type, mine.is_repeated) == (theirs.type, theirs.is_repeated), mine.name
