"""Conversions between the plain data of ``footfall.state`` and ``footfall.v1``.

``AvatarState``, ``Skeleton`` and ``SceneState`` travel as the protobuf
messages of ``proto/footfall/v1/footfall.proto``: arrays are flattened
row-major into packed ``repeated double`` fields, strings of the closed sets
(method, plan status, swing foot) become enums. Encoding then decoding gives
back equal objects (float64 arrays are carried exactly).

Decoding checks shapes and enum values and raises ``ValueError`` naming the
field; finiteness and plausibility are the server's job
(``footfall.server.validation``), so a viewer may decode what a trusted server sent
without paying for those checks twice.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.state import (
    AvatarState,
    FootState,
    SceneState,
    Skeleton,
    StepPlanState,
)

SCHEMA = "footfall.v1"
"""Protobuf package of every message this module writes."""

METHOD_TO_PROTO: dict[str, int] = {
    "cps": pb.METHOD_CPS,
    "cps-fixed": pb.METHOD_CPS_FIXED,
    "capture-point": pb.METHOD_CAPTURE_POINT,
    "procedural": pb.METHOD_PROCEDURAL,
}
METHOD_FROM_PROTO: dict[int, str] = {value: key for key, value in METHOD_TO_PROTO.items()}

PLAN_STATUS_TO_PROTO: dict[str, int] = {
    "feasible": pb.PLAN_STATUS_FEASIBLE,
    "fallback": pb.PLAN_STATUS_FALLBACK,
    "captured": pb.PLAN_STATUS_CAPTURED,
    "none": pb.PLAN_STATUS_NONE,
}
PLAN_STATUS_FROM_PROTO: dict[int, str] = {value: key for key, value in PLAN_STATUS_TO_PROTO.items()}

FOOT_TO_PROTO: dict[str, int] = {
    "": pb.FOOT_UNSPECIFIED,
    "left": pb.FOOT_LEFT,
    "right": pb.FOOT_RIGHT,
}
FOOT_FROM_PROTO: dict[int, str] = {value: key for key, value in FOOT_TO_PROTO.items()}


def _flat(values: np.ndarray | Sequence[float]) -> list[float]:
    return np.asarray(values, dtype=np.float64).ravel().tolist()


def _array(values: Iterable[float], name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Packed doubles as a float64 array of ``shape`` (``-1`` allowed once)."""
    if isinstance(values, np.ndarray):
        array = values.astype(np.float64)  # a copy: the decoded state owns its arrays
    else:
        array = np.fromiter(values, dtype=np.float64)
    try:
        return array.reshape(shape)
    except ValueError:
        raise ValueError(
            f"{name}: expected {len(shape)}-d shape {shape} (-1 = any), got {array.size} values"
        ) from None


def _enum(table: Mapping[int, str], value: int, name: str) -> str:
    try:
        return table[value]
    except KeyError:
        raise ValueError(
            f"{name}: expected one of {sorted(table)}, got enum value {value}"
        ) from None


def _lookup(table: Mapping[str, int], value: str, name: str) -> int:
    try:
        return table[value]
    except KeyError:
        raise ValueError(f"{name}: expected one of {sorted(table)}, got {value!r}") from None


def foot_to_proto(foot: FootState, message: pb.FootState) -> None:
    """Fill ``message`` from ``foot``."""
    message.position[:] = _flat(foot.position)
    message.yaw = float(foot.yaw)
    message.in_contact = bool(foot.in_contact)
    message.roll = float(foot.roll_rad)


def foot_from_proto(message: pb.FootState, name: str = "foot") -> FootState:
    """The ``FootState`` of ``message``; ``name`` prefixes error messages."""
    return FootState(
        position=_array(message.position, f"{name}.position", (3,)),
        yaw=float(message.yaw),
        in_contact=bool(message.in_contact),
        roll_rad=float(message.roll),
    )


def state_to_proto(state: AvatarState, message: pb.AvatarState | None = None) -> pb.AvatarState:
    """Encode one avatar state.

    Args:
        state: The state of one tick.
        message: Message to fill (cleared first); a new one when ``None``.

    Returns:
        The filled ``footfall.v1.AvatarState``.

    Raises:
        ValueError: For a method, plan status or swing foot outside the known sets.
    """
    if message is None:
        message = pb.AvatarState()
    else:
        message.Clear()
    message.user = state.user
    message.session_id = state.session_id
    message.sequence = int(state.sequence)
    message.tracking_time_s = float(state.tracking_time_s)
    message.send_time_s = float(state.send_time_s)
    message.sample_time_s = float(state.sample_time_s)
    message.method = _lookup(METHOD_TO_PROTO, state.method, "method")  # type: ignore[assignment]
    message.root_position[:] = _flat(state.root_position)
    message.root_orientation[:] = _flat(state.root_orientation)
    message.joint_angles[:] = _flat(state.joint_angles)
    message.segment_positions[:] = _flat(state.segment_positions)
    message.segment_orientations[:] = _flat(state.segment_orientations)
    foot_to_proto(state.feet[0], message.left_foot)
    foot_to_proto(state.feet[1], message.right_foot)
    message.com_tracked[:] = _flat(state.com_tracked)
    message.com_body[:] = _flat(state.com_body)
    message.zmp[:] = _flat(state.zmp)
    message.support_polygon[:] = _flat(state.support_polygon)
    plan = state.plan
    message.plan.status = _lookup(  # type: ignore[assignment]
        PLAN_STATUS_TO_PROTO, plan.status, "plan.status"
    )
    message.plan.swing_foot = _lookup(  # type: ignore[assignment]
        FOOT_TO_PROTO, plan.swing_foot, "plan.swing_foot"
    )
    message.plan.landing[:] = _flat(plan.landing)
    message.plan.duration_s = float(plan.duration_s)
    message.plan.alpha = float(plan.alpha)
    message.plan.omega_i = float(plan.omega_i)
    message.plan.region_index = int(plan.region_index)
    for key, value in state.metrics.items():
        message.metrics[key] = float(value)
    return message


def state_from_proto(message: pb.AvatarState) -> AvatarState:
    """Decode one avatar state.

    Raises:
        ValueError: When an array has the wrong number of values or an enum
            is unknown (the message names the field).
    """
    segment_positions = _array(message.segment_positions, "segment_positions", (-1, 3))
    segment_orientations = _array(message.segment_orientations, "segment_orientations", (-1, 4))
    if segment_positions.shape[0] != segment_orientations.shape[0]:
        raise ValueError(
            f"segment_orientations: expected {segment_positions.shape[0]} segments "
            f"(as segment_positions), got {segment_orientations.shape[0]}"
        )
    plan = message.plan
    return AvatarState(
        user=message.user,
        session_id=message.session_id,
        sequence=int(message.sequence),
        tracking_time_s=float(message.tracking_time_s),
        send_time_s=float(message.send_time_s),
        method=_enum(METHOD_FROM_PROTO, message.method, "method"),
        root_position=_array(message.root_position, "root_position", (3,)),
        root_orientation=_array(message.root_orientation, "root_orientation", (4,)),
        joint_angles=_array(message.joint_angles, "joint_angles", (-1,)),
        segment_positions=segment_positions,
        segment_orientations=segment_orientations,
        feet=(
            foot_from_proto(message.left_foot, "left_foot"),
            foot_from_proto(message.right_foot, "right_foot"),
        ),
        com_tracked=_array(message.com_tracked, "com_tracked", (3,)),
        com_body=_array(message.com_body, "com_body", (3,)),
        zmp=_array(message.zmp, "zmp", (3,)),
        support_polygon=_array(message.support_polygon, "support_polygon", (-1, 2)),
        plan=StepPlanState(
            status=_enum(PLAN_STATUS_FROM_PROTO, plan.status, "plan.status"),
            swing_foot=_enum(FOOT_FROM_PROTO, plan.swing_foot, "plan.swing_foot"),
            landing=_array(plan.landing, "plan.landing", (3,)),
            duration_s=float(plan.duration_s),
            alpha=float(plan.alpha),
            omega_i=float(plan.omega_i),
            region_index=int(plan.region_index),
        ),
        metrics={key: float(value) for key, value in message.metrics.items()},
        sample_time_s=float(message.sample_time_s),
    )


def _raw(raw: bytes, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """Raw little-endian doubles (a packed field read through a view) as an array."""
    if len(raw) % 8:
        raise ValueError(f"{name}: expected whole doubles, got {len(raw)} bytes")
    return _array(np.frombuffer(raw, dtype="<f8"), name, shape)


def state_from_view(view: pb.AvatarStateView) -> AvatarState:
    """Decode one avatar state from its wire-compatible view.

    Arrays come straight from the packed bytes instead of one Python float
    per value as in ``state_from_proto``.

    Raises:
        ValueError: As ``state_from_proto``.
    """
    segment_positions = _raw(view.segment_positions, "segment_positions", (-1, 3))
    segment_orientations = _raw(view.segment_orientations, "segment_orientations", (-1, 4))
    if segment_positions.shape[0] != segment_orientations.shape[0]:
        raise ValueError(
            f"segment_orientations: expected {segment_positions.shape[0]} segments "
            f"(as segment_positions), got {segment_orientations.shape[0]}"
        )
    plan = view.plan
    left, right = view.left_foot, view.right_foot
    return AvatarState(
        user=view.user,
        session_id=view.session_id,
        sequence=int(view.sequence),
        tracking_time_s=float(view.tracking_time_s),
        send_time_s=float(view.send_time_s),
        method=_enum(METHOD_FROM_PROTO, view.method, "method"),
        root_position=_raw(view.root_position, "root_position", (3,)),
        root_orientation=_raw(view.root_orientation, "root_orientation", (4,)),
        joint_angles=_raw(view.joint_angles, "joint_angles", (-1,)),
        segment_positions=segment_positions,
        segment_orientations=segment_orientations,
        feet=(
            FootState(
                _raw(left.position, "left_foot.position", (3,)),
                float(left.yaw),
                bool(left.in_contact),
                float(left.roll),
            ),
            FootState(
                _raw(right.position, "right_foot.position", (3,)),
                float(right.yaw),
                bool(right.in_contact),
                float(right.roll),
            ),
        ),
        com_tracked=_raw(view.com_tracked, "com_tracked", (3,)),
        com_body=_raw(view.com_body, "com_body", (3,)),
        zmp=_raw(view.zmp, "zmp", (3,)),
        support_polygon=_raw(view.support_polygon, "support_polygon", (-1, 2)),
        plan=StepPlanState(
            status=_enum(PLAN_STATUS_FROM_PROTO, plan.status, "plan.status"),
            swing_foot=_enum(FOOT_FROM_PROTO, plan.swing_foot, "plan.swing_foot"),
            landing=_raw(plan.landing, "plan.landing", (3,)),
            duration_s=float(plan.duration_s),
            alpha=float(plan.alpha),
            omega_i=float(plan.omega_i),
            region_index=int(plan.region_index),
        ),
        metrics={entry.key: float(entry.value) for entry in view.metrics},
        sample_time_s=float(view.sample_time_s),
    )


def skeleton_to_proto(
    skeleton: Skeleton, user: str, session_id: str, message: pb.Skeleton | None = None
) -> pb.Skeleton:
    """Encode a skeleton, tagged with the user and session it belongs to."""
    if message is None:
        message = pb.Skeleton()
    else:
        message.Clear()
    message.user = user
    message.session_id = session_id
    message.segment_names[:] = list(skeleton.segment_names)
    message.parents[:] = [int(parent) for parent in skeleton.parents]
    message.distal_offsets[:] = _flat(skeleton.distal_offsets)
    message.radii[:] = _flat(skeleton.radii)
    message.lengths[:] = _flat(skeleton.lengths)
    message.masses[:] = _flat(skeleton.masses)
    message.joint_names[:] = list(skeleton.joint_names)
    message.height_m = float(skeleton.height_m)
    message.mass_kg = float(skeleton.mass_kg)
    message.colour[:] = _flat(skeleton.colour)
    return message


def skeleton_from_proto(message: pb.Skeleton) -> Skeleton:
    """Decode a skeleton (its ``user``/``session_id`` tags are on the message).

    Raises:
        ValueError: When a per-segment array does not have one entry per
            segment name, or the colour is not three values.
    """
    count = len(message.segment_names)
    colour = _array(message.colour, "colour", (3,))
    return Skeleton(
        segment_names=tuple(message.segment_names),
        parents=tuple(_array(message.parents, "parents", (count,)).astype(int).tolist()),
        distal_offsets=_array(message.distal_offsets, "distal_offsets", (count, 3)),
        radii=_array(message.radii, "radii", (count,)),
        lengths=_array(message.lengths, "lengths", (count,)),
        masses=_array(message.masses, "masses", (count,)),
        joint_names=tuple(message.joint_names),
        height_m=float(message.height_m),
        mass_kg=float(message.mass_kg),
        colour=(float(colour[0]), float(colour[1]), float(colour[2])),
    )


def scene_to_proto(
    scene: SceneState,
    *,
    kind: int = pb.SCENE_KIND_FULL,
    include_skeletons: bool = True,
    message: pb.SceneState | None = None,
) -> pb.SceneState:
    """Encode a scene.

    Args:
        scene: The scene; every avatar should have a skeleton under the same user.
        kind: ``SCENE_KIND_FULL`` (every live avatar) or ``SCENE_KIND_UPDATE``.
        include_skeletons: Whether to carry every skeleton (then ``keyframe``
            is set).
        message: Message to fill (cleared first); a new one when ``None``.

    Returns:
        The filled ``footfall.v1.SceneState``.
    """
    if message is None:
        message = pb.SceneState()
    else:
        message.Clear()
    message.server_time_s = float(scene.server_time_s)
    message.sequence = int(scene.sequence)
    message.kind = kind  # type: ignore[assignment]
    for state in scene.avatars.values():
        state_to_proto(state, message.avatars.add())
    if include_skeletons:
        message.keyframe = True
        for user, skeleton in scene.skeletons.items():
            session_id = scene.avatars[user].session_id if user in scene.avatars else ""
            skeleton_to_proto(skeleton, user, session_id, message.skeletons.add())
    message.removed[:] = list(scene.removed)
    return message


def scene_from_proto(
    message: pb.SceneState, skeletons: Mapping[str, Skeleton] | None = None
) -> SceneState:
    """Decode a scene.

    Args:
        message: A ``SceneState``.
        skeletons: Skeletons already known (from earlier messages), by user;
            the message's own skeletons take precedence. Only skeletons of
            users present in the scene are kept.

    Returns:
        The scene; when an avatar appears twice (an update batch), the last
        state wins.
    """
    avatars = {state.user: state_from_proto(state) for state in message.avatars}
    known = dict(skeletons or {})
    for skeleton in message.skeletons:
        known[skeleton.user] = skeleton_from_proto(skeleton)
    return SceneState(
        server_time_s=float(message.server_time_s),
        sequence=int(message.sequence),
        avatars=avatars,
        skeletons={user: known[user] for user in avatars if user in known},
        removed=tuple(message.removed),
    )
