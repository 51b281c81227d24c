"""Checks on what clients send: hostile input is rejected, counted and logged once.

Pure functions over parsed ``footfall.v1`` messages (no sockets). Each check
returns ``None`` for an acceptable message or a ``Verdict`` whose ``reason``
is one of ``REASONS``; ``RejectionLog`` counts verdicts by reason and logs
the first one of each reason from each source only.
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from footfall.proto.footfall.v1 import footfall_pb2 as pb

REASONS: tuple[str, ...] = (
    "oversized",  # frame larger than the cap
    "multipart",  # not exactly one payload frame
    "malformed",  # not a parsable protobuf
    "wrong_type",  # parsed, but not one of the ClientMessage kinds
    "missing_field",  # user / session id / required arrays absent
    "bad_shape",  # array lengths inconsistent with each other or the skeleton
    "not_finite",  # NaN or infinity
    "absurd_value",  # finite but far outside what a body can be
    "unknown_enum",  # method / plan status / foot value not in the schema
    "stale_sequence",  # sequence not above the session's last one (replay, reorder)
    "user_taken",  # another live session already owns this user name
    "bad_skeleton",  # skeleton that is not a tree of named segments
    "scene_full",  # a new user while the scene holds max_avatars
    "internal_error",  # a message that broke the server's own code (logged with a traceback)
)
"""Every rejection reason, as counted by the server and shown by the probe."""


@dataclass(frozen=True)
class Limits:
    """What a plausible message looks like.

    Attributes:
        max_abs_position_m: Largest coordinate of any position, in m.
        max_abs_angle_rad: Largest joint angle or yaw, in rad.
        max_segments: Most segments of a skeleton.
        max_joints: Most joint degrees of freedom.
        max_polygon_vertices: Most support-polygon vertices.
        max_metrics: Most live metrics per state.
        max_name_length: Longest user, session, segment or metric name.
        quaternion_norm_tolerance: Allowed deviation of a quaternion's norm from 1.
        height_range_m: Allowed user height, in m.
        mass_range_kg: Allowed user mass, in kg.
    """

    max_abs_position_m: float = 10_000.0
    max_abs_angle_rad: float = 100.0
    max_segments: int = 256
    max_joints: int = 1024
    max_polygon_vertices: int = 64
    max_metrics: int = 64
    max_name_length: int = 64
    quaternion_norm_tolerance: float = 0.05
    height_range_m: tuple[float, float] = (0.3, 3.0)
    mass_range_kg: tuple[float, float] = (5.0, 500.0)


DEFAULT_LIMITS = Limits()

_METHODS = frozenset(pb.Method.values()) - {pb.METHOD_UNSPECIFIED}
_PLAN_STATUSES = frozenset(pb.PlanStatus.values())
_FEET = frozenset(pb.Foot.values())


@dataclass(frozen=True)
class Verdict:
    """Why a message was rejected: a ``REASONS`` entry and a human detail."""

    reason: str
    detail: str


def _finite_and_bounded(values: Iterable[float], bound: float, name: str) -> Verdict | None:
    values = list(values)
    if not values:
        return None
    if not math.isfinite(sum(values)):
        return Verdict("not_finite", f"{name} holds NaN or infinity")
    if max(values) > bound or min(values) < -bound:
        return Verdict("absurd_value", f"{name} exceeds +-{bound:g}")
    return None


def _name(value: str, field: str, limits: Limits) -> Verdict | None:
    if not value:
        return Verdict("missing_field", f"{field} is empty")
    if len(value) > limits.max_name_length or not value.isprintable():
        return Verdict(
            "absurd_value",
            f"{field} must be printable and at most {limits.max_name_length} characters",
        )
    return None


def as_view(state: pb.AvatarState) -> pb.AvatarStateView:
    """The ``AvatarStateView`` of a parsed state (for tools and tests)."""
    return pb.AvatarStateView.FromString(state.SerializeToString())


class StateNumbers(NamedTuple):
    """What a state that passed ``check_state_structure`` leaves to ``check_numbers``.

    Attributes:
        state: The view the numbers come from (to name a bad field).
        layout: ``(S, J, K)``: segments, joint angles, polygon vertices.
        positions: Raw little-endian doubles of every position, in
            ``_position_fields`` order.
        angles: Raw doubles of ``joint_angles``.
        quaternions: Raw doubles of ``root_orientation`` then
            ``segment_orientations``.
    """

    state: pb.AvatarStateView
    layout: tuple[int, int, int]
    positions: bytes
    angles: bytes
    quaternions: bytes


def _position_fields(state: pb.AvatarStateView) -> tuple[tuple[str, bytes], ...]:
    return (
        ("segment_positions", state.segment_positions),
        ("root_position", state.root_position),
        ("com_tracked", state.com_tracked),
        ("com_body", state.com_body),
        ("zmp", state.zmp),
        ("left_foot.position", state.left_foot.position),
        ("right_foot.position", state.right_foot.position),
        ("plan.landing", state.plan.landing),
        ("support_polygon", state.support_polygon),
    )


def _name_the_bad_value(state: pb.AvatarStateView, limits: Limits) -> Verdict:
    """Slow path once a vectorized check failed: which field, and why."""
    tolerance = limits.quaternion_norm_tolerance
    fields = (
        *((name, raw, limits.max_abs_position_m) for name, raw in _position_fields(state)),
        ("joint_angles", state.joint_angles, limits.max_abs_angle_rad),
        ("root_orientation", state.root_orientation, 1.0 + tolerance),
        ("segment_orientations", state.segment_orientations, 1.0 + tolerance),
    )
    for name, raw, bound in fields:
        verdict = _finite_and_bounded(np.frombuffer(raw, dtype="<f8").tolist(), bound, name)
        if verdict:
            return verdict
    quaternions = np.frombuffer(
        state.root_orientation + state.segment_orientations, dtype="<f8"
    ).reshape(-1, 4)
    worst = int(np.argmax(np.abs(_squared_norms(quaternions) - 1.0)))
    name = "root_orientation" if worst == 0 else f"segment_orientations[{worst - 1}]"
    return Verdict("absurd_value", f"{name} is not a unit quaternion")


def check_state_structure(
    state: pb.AvatarStateView,
    segment_count: int | None = None,
    joint_count: int | None = None,
    limits: Limits = DEFAULT_LIMITS,
    names_checked: bool = False,
) -> Verdict | StateNumbers:
    """First half of ``check_state``: names, enums, shapes and scalars.

    Returns:
        The first failure found, or the arrays left for ``check_numbers``
        (which checks many states at once).
    """
    if not names_checked:
        verdict = _name(state.user, "user", limits) or _name(state.session_id, "session_id", limits)
        if verdict:
            return verdict
    plan = state.plan
    if (
        state.method not in _METHODS
        or plan.status not in _PLAN_STATUSES
        or plan.swing_foot not in _FEET
    ):
        return Verdict("unknown_enum", "method, plan.status or plan.swing_foot not in the schema")
    # One read of every array field (each attribute of a view is a lookup).
    left, right = state.left_foot, state.right_foot
    segment_positions = state.segment_positions
    root_position = state.root_position
    com_tracked, com_body, zmp = state.com_tracked, state.com_body, state.zmp
    left_position, right_position = left.position, right.position
    landing = plan.landing
    polygon = state.support_polygon
    root_orientation = state.root_orientation
    orientations = state.segment_orientations
    joints_raw = state.joint_angles
    size = len(segment_positions)
    count = size // 24
    if not (
        size == 24 * count
        and len(root_position) == 24
        and len(com_tracked) == 24
        and len(com_body) == 24
        and len(zmp) == 24
        and len(left_position) == 24
        and len(right_position) == 24
        and len(landing) == 24
    ):  # name the first wrong field (the order of _position_fields)
        expected = (24 * count, 24, 24, 24, 24, 24, 24, 24)
        for (name, raw), wanted in zip(_position_fields(state), expected, strict=False):
            if len(raw) != wanted:
                return Verdict(
                    "bad_shape", f"{name} has {len(raw) / 8:g} values, expected {wanted // 8}"
                )
    if len(root_orientation) != 32 or len(orientations) != 32 * count:
        return Verdict(
            "bad_shape",
            f"root_orientation / segment_orientations have {len(root_orientation) / 8:g} / "
            f"{len(orientations) / 8:g} values, expected 4 / {4 * count}",
        )
    if len(joints_raw) % 8 or len(polygon) % 16:
        return Verdict("bad_shape", "joint_angles or support_polygon has a partial value")
    joints, vertices = len(joints_raw) // 8, len(polygon) // 16
    if count > limits.max_segments or joints > limits.max_joints:
        return Verdict("absurd_value", "too many segments or joints")
    if vertices > limits.max_polygon_vertices:
        return Verdict("bad_shape", f"support_polygon has {vertices} vertices")
    if segment_count is not None and count != segment_count:
        return Verdict("bad_shape", f"{count} segments, the skeleton has {segment_count}")
    if joint_count is not None and joints != joint_count:
        return Verdict("bad_shape", f"{joints} joint angles, the skeleton has {joint_count}")
    left_yaw, right_yaw = left.yaw, right.yaw
    left_roll, right_roll = left.roll, right.roll
    duration = plan.duration_s  # +inf: no contact switch planned (captured)
    send_time_s, sample_time_s = state.send_time_s, state.sample_time_s
    alpha, omega_i = plan.alpha, plan.omega_i
    scalars = (
        state.tracking_time_s, send_time_s, alpha, omega_i, left_yaw, right_yaw, left_roll,
        right_roll, sample_time_s,
    )
    if not math.isfinite(sum(scalars)) or math.isnan(duration):
        return Verdict("not_finite", "a time, foot angle or plan scalar holds NaN or infinity")
    angle = limits.max_abs_angle_rad
    if max(abs(left_yaw), abs(right_yaw), abs(left_roll), abs(right_roll)) > angle:
        return Verdict("absurd_value", f"foot yaw or roll exceeds +-{angle:g}")
    if send_time_s <= 0.0 or not (0.0 <= duration <= 1e3 or duration == math.inf):
        return Verdict("absurd_value", "send_time_s or plan.duration_s out of range")
    if sample_time_s < 0.0:
        return Verdict("absurd_value", "sample_time_s is negative")
    if abs(omega_i) > 1e3 or abs(alpha) > 1e3:
        return Verdict("absurd_value", "plan.omega_i or plan.alpha out of range")
    metrics = state.metrics
    if metrics:
        if len(metrics) > limits.max_metrics:
            return Verdict("absurd_value", f"{len(metrics)} metrics, at most {limits.max_metrics}")
        for entry in metrics:
            value = entry.value
            if not math.isfinite(value):
                return Verdict("not_finite", "metrics holds NaN or infinity")
            if abs(value) > 1e12:
                return Verdict("absurd_value", "metrics exceeds +-1e+12")
            key = entry.key
            if not key or len(key) > limits.max_name_length or not key.isprintable():
                verdict = _name(key, "metrics key", limits)
                if verdict:
                    return verdict
    return StateNumbers(
        state,
        (count, joints, vertices),
        b"".join(
            (
                segment_positions,
                root_position,
                com_tracked,
                com_body,
                zmp,
                left_position,
                right_position,
                landing,
                polygon,
            )
        ),
        joints_raw,
        root_orientation + orientations,
    )


def _squared_norms(quaternions: np.ndarray) -> np.ndarray:
    """Squared norm of every row of an ``(N, 4)`` array (one formula for both paths).

    A hostile 1e200 squares to inf, which fails the bound as it should: no warning.
    """
    with np.errstate(over="ignore"):
        return np.add.reduce(np.square(quaternions), axis=1)


def _all_fine(items: Sequence[StateNumbers], limits: Limits) -> bool:
    """Whether every number of every item passes: one pass over the whole batch.

    The usual case (nothing wrong) costs a few array operations per batch,
    whatever the layouts; ``check_numbers`` looks item by item only after a
    ``False`` here. NaN fails every comparison (``maximum`` propagates it).
    """
    positions = np.frombuffer(b"".join([item.positions for item in items]), dtype="<f8")
    if positions.size and not np.maximum.reduce(np.abs(positions)) <= limits.max_abs_position_m:
        return False
    angles = np.frombuffer(b"".join([item.angles for item in items]), dtype="<f8")
    if angles.size and not np.maximum.reduce(np.abs(angles)) <= limits.max_abs_angle_rad:
        return False
    quaternions = np.frombuffer(b"".join([item.quaternions for item in items]), dtype="<f8")
    if quaternions.size:
        tolerance = limits.quaternion_norm_tolerance
        squared = _squared_norms(quaternions.reshape(-1, 4))
        if not (
            np.minimum.reduce(squared) >= (1.0 - tolerance) ** 2
            and np.maximum.reduce(squared) <= (1.0 + tolerance) ** 2
        ):
            return False
    return True


def check_numbers(
    items: Sequence[StateNumbers], limits: Limits = DEFAULT_LIMITS
) -> list[Verdict | None]:
    """Second half of ``check_state``, vectorized over many states.

    Every position and joint angle must be finite and within the limits,
    every quaternion of unit norm within the tolerance.

    Returns:
        One entry per item: ``None`` when its numbers are fine.
    """
    verdicts: list[Verdict | None] = [None] * len(items)
    if not items or _all_fine(items, limits):
        return verdicts
    groups: dict[tuple[int, int, int], list[int]] = {}
    for index, item in enumerate(items):
        groups.setdefault(item.layout, []).append(index)
    tolerance = limits.quaternion_norm_tolerance
    low, high = (1.0 - tolerance) ** 2, (1.0 + tolerance) ** 2
    for indices in groups.values():
        rows = len(indices)
        positions = np.frombuffer(b"".join([items[k].positions for k in indices]), dtype="<f8")
        angles = np.frombuffer(b"".join([items[k].angles for k in indices]), dtype="<f8")
        good = (np.abs(positions.reshape(rows, -1)) <= limits.max_abs_position_m).all(axis=1)
        good &= (np.abs(angles.reshape(rows, -1)) <= limits.max_abs_angle_rad).all(axis=1)
        quaternions = np.frombuffer(b"".join([items[k].quaternions for k in indices]), dtype="<f8")
        squared = _squared_norms(quaternions.reshape(-1, 4)).reshape(rows, -1)
        good &= ((squared >= low) & (squared <= high)).all(axis=1)  # NaN fails too
        for position in np.flatnonzero(~good):
            index = indices[int(position)]
            verdicts[index] = _name_the_bad_value(items[index].state, limits)
    return verdicts


def check_state(
    state: pb.AvatarStateView,
    segment_count: int | None = None,
    joint_count: int | None = None,
    limits: Limits = DEFAULT_LIMITS,
    names_checked: bool = False,
) -> Verdict | None:
    """Check one avatar state on its own and against its skeleton's sizes.

    Works on the wire-compatible ``AvatarStateView`` (arrays as raw
    little-endian bytes, see ``footfall.proto``). The server runs the same
    two halves over a whole batch (``check_state_structure`` per message,
    then ``check_numbers`` once).

    Args:
        state: The parsed view of the state.
        segment_count: ``S`` of the session's skeleton, ``None`` when unknown.
        joint_count: ``J`` of the session's skeleton, ``None`` when unknown.
        limits: Plausibility bounds.
        names_checked: The user and session were already accepted (they
            name a live session), skip their checks.

    Returns:
        ``None`` when acceptable, else the first failure found.
    """
    result = check_state_structure(state, segment_count, joint_count, limits, names_checked)
    if isinstance(result, Verdict):
        return result
    return check_numbers([result], limits)[0]


def check_skeleton(skeleton: pb.Skeleton, limits: Limits = DEFAULT_LIMITS) -> Verdict | None:
    """Check a skeleton: names, a parent tree, positive sizes, plausible body."""
    verdict = _name(skeleton.user, "user", limits) or _name(
        skeleton.session_id, "session_id", limits
    )
    if verdict:
        return verdict
    count = len(skeleton.segment_names)
    if count > limits.max_segments:
        return Verdict("bad_skeleton", f"{count} segments, expected 0..{limits.max_segments}")
    if len(skeleton.joint_names) > limits.max_joints:
        return Verdict("bad_skeleton", f"{len(skeleton.joint_names)} joints")
    for name, got, expected in (
        ("parents", len(skeleton.parents), count),
        ("distal_offsets", len(skeleton.distal_offsets), 3 * count),
        ("radii", len(skeleton.radii), count),
        ("lengths", len(skeleton.lengths), count),
        ("masses", len(skeleton.masses), count),
        ("colour", len(skeleton.colour), 3),
    ):
        if got != expected:
            return Verdict("bad_shape", f"skeleton {name} has {got} values, expected {expected}")
    for names, field in ((skeleton.segment_names, "segment name"), (skeleton.joint_names, "joint")):
        for value in names:
            verdict = _name(value, field, limits)
            if verdict:
                return Verdict("bad_skeleton", verdict.detail)
    parents = list(skeleton.parents)
    if (
        count
        and parents.count(-1) != 1
        or any(not -1 <= p < count or p == k for k, p in enumerate(parents))
    ):
        return Verdict("bad_skeleton", "parents must name one root (-1) and in-range parents")
    for start in range(count):  # every chain must reach the root: no cycles
        node, steps = start, 0
        while node != -1 and steps <= count:
            node, steps = parents[node], steps + 1
        if node != -1:
            return Verdict("bad_skeleton", f"segment {start} is on a parent cycle")
    for name, values, bound in (
        ("distal_offsets", skeleton.distal_offsets, 10.0),
        ("radii", skeleton.radii, 10.0),
        ("lengths", skeleton.lengths, 10.0),
        ("masses", skeleton.masses, 1000.0),
        ("colour", skeleton.colour, 1.0),
    ):
        verdict = _finite_and_bounded(values, bound, f"skeleton {name}")
        if verdict:
            return verdict
    if min((*skeleton.radii, *skeleton.lengths, *skeleton.masses), default=0.0) < 0:
        return Verdict("absurd_value", "skeleton radii, lengths and masses must be >= 0")
    if min(skeleton.colour) < 0:
        return Verdict("absurd_value", "skeleton colour must be in [0, 1]")
    low, high = limits.height_range_m
    if not low <= skeleton.height_m <= high:  # also false for NaN
        return Verdict("absurd_value", f"height_m must be in [{low:g}, {high:g}]")
    low, high = limits.mass_range_kg
    if not low <= skeleton.mass_kg <= high:
        return Verdict("absurd_value", f"mass_kg must be in [{low:g}, {high:g}]")
    return None


class RejectionLog:
    """Counts rejections by reason; logs the first of each reason per source.

    Args:
        logger: Where warnings go.
        max_sources: Bound on remembered (source, reason) pairs, so that a
            flood of new sources cannot grow memory; beyond it nothing new is
            logged, counting goes on.
    """

    def __init__(self, logger: logging.Logger, max_sources: int = 10_000) -> None:
        self.counts: Counter[str] = Counter()
        self._logged: set[tuple[str, str]] = set()
        self._logger = logger
        self._max_sources = max_sources

    def reject(self, source: str, verdict: Verdict) -> bool:
        """Count ``verdict``; log it if it is new for ``source``.

        Returns:
            Whether it was logged (the first of its reason from this source).
        """
        self.counts[verdict.reason] += 1
        key = (source, verdict.reason)
        if key in self._logged or len(self._logged) >= self._max_sources:
            return False
        self._logged.add(key)
        self._logger.warning(
            "rejected %s from %s: %s (further '%s' from this source are counted, not logged)",
            verdict.reason,
            source,
            verdict.detail,
            verdict.reason,
        )
        return True
