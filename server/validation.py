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
from collections.abc import Iterable
from dataclasses import dataclass
from itertools import chain

import numpy as np

from proto.footfall.v1 import footfall_pb2 as pb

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


def check_state(
    state: pb.AvatarState,
    segment_count: int | None = None,
    joint_count: int | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> Verdict | None:
    """Check one avatar state on its own and against its skeleton's sizes.

    Args:
        state: The parsed state.
        segment_count: ``S`` of the session's skeleton, ``None`` when unknown.
        joint_count: ``J`` of the session's skeleton, ``None`` when unknown.
        limits: Plausibility bounds.

    Returns:
        ``None`` when acceptable, else the first failure found.
    """
    verdict = _name(state.user, "user", limits) or _name(state.session_id, "session_id", limits)
    if verdict:
        return verdict
    if (
        state.method not in _METHODS
        or state.plan.status not in _PLAN_STATUSES
        or state.plan.swing_foot not in _FEET
    ):
        return Verdict("unknown_enum", "method, plan.status or plan.swing_foot not in the schema")
    positions = state.segment_positions
    orientations = state.segment_orientations
    count = len(positions) // 3
    shapes = (
        ("root_position", len(state.root_position), 3),
        ("root_orientation", len(state.root_orientation), 4),
        ("com_tracked", len(state.com_tracked), 3),
        ("com_body", len(state.com_body), 3),
        ("zmp", len(state.zmp), 3),
        ("left_foot.position", len(state.left_foot.position), 3),
        ("right_foot.position", len(state.right_foot.position), 3),
        ("plan.landing", len(state.plan.landing), 3),
        ("segment_positions", len(positions), 3 * count),
        ("segment_orientations", len(orientations), 4 * count),
    )
    for name, got, expected in shapes:
        if got != expected:
            return Verdict("bad_shape", f"{name} has {got} values, expected {expected}")
    if count > limits.max_segments or len(state.joint_angles) > limits.max_joints:
        return Verdict("absurd_value", "too many segments or joints")
    if segment_count is not None and count != segment_count:
        return Verdict("bad_shape", f"{count} segments, the skeleton has {segment_count}")
    if joint_count is not None and len(state.joint_angles) != joint_count:
        return Verdict(
            "bad_shape", f"{len(state.joint_angles)} joint angles, the skeleton has {joint_count}"
        )
    polygon = state.support_polygon
    if len(polygon) % 2 or len(polygon) // 2 > limits.max_polygon_vertices:
        return Verdict("bad_shape", f"support_polygon has {len(polygon)} values")
    if len(state.metrics) > limits.max_metrics:
        return Verdict(
            "absurd_value", f"{len(state.metrics)} metrics, at most {limits.max_metrics}"
        )
    position_fields = (
        ("segment_positions", positions),
        ("root_position", state.root_position),
        ("com_tracked", state.com_tracked),
        ("com_body", state.com_body),
        ("zmp", state.zmp),
        ("support_polygon", polygon),
        ("left_foot.position", state.left_foot.position),
        ("right_foot.position", state.right_foot.position),
        ("plan.landing", state.plan.landing),
    )
    all_positions = np.fromiter(chain.from_iterable(field for _, field in position_fields), float)
    bound = limits.max_abs_position_m
    if not (np.abs(all_positions) <= bound).all():  # false for NaN too
        for name, values in position_fields:  # slow path: name the field
            verdict = _finite_and_bounded(values, bound, name)
            if verdict:
                return verdict
    angle = limits.max_abs_angle_rad
    plan = state.plan
    scalars = (
        state.tracking_time_s,
        state.send_time_s,
        plan.alpha,
        plan.omega_i,
    )
    verdict = (
        _finite_and_bounded(state.joint_angles, angle, "joint_angles")
        or _finite_and_bounded((state.left_foot.yaw, state.right_foot.yaw), angle, "foot yaw")
        or _finite_and_bounded(state.metrics.values(), 1e12, "metrics")
    )
    if verdict:
        return verdict
    if not math.isfinite(sum(scalars)):
        return Verdict("not_finite", "a time or plan scalar holds NaN or infinity")
    duration = plan.duration_s  # +inf: no contact switch planned (captured)
    if math.isnan(duration):
        return Verdict("not_finite", "plan.duration_s is NaN")
    if state.send_time_s <= 0.0 or not (0.0 <= duration <= 1e3 or duration == math.inf):
        return Verdict("absurd_value", "send_time_s or plan.duration_s out of range")
    if abs(plan.omega_i) > 1e3 or abs(plan.alpha) > 1e3:
        return Verdict("absurd_value", "plan.omega_i or plan.alpha out of range")
    for key in state.metrics:
        verdict = _name(key, "metrics key", limits)
        if verdict:
            return verdict
    quaternions = np.fromiter(chain(state.root_orientation, orientations), float).reshape(-1, 4)
    if not np.isfinite(quaternions).all():
        return Verdict("not_finite", "root_orientation or segment_orientations holds NaN or inf")
    norms = np.sqrt(np.einsum("ij,ij->i", quaternions, quaternions))
    worst = int(np.argmax(np.abs(norms - 1.0)))
    if abs(norms[worst] - 1.0) > limits.quaternion_norm_tolerance:
        name = "root_orientation" if worst == 0 else f"segment_orientations[{worst - 1}]"
        return Verdict("absurd_value", f"{name} is not a unit quaternion")
    return None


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
