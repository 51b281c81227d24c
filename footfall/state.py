"""Plain data objects that flow from a client's tick to the server and viewer.

These are the arrows of SPEC §11 after the body: one ``AvatarState`` per tick
and one ``Skeleton`` per avatar (sent on join). They hold numpy arrays and
plain Python values only: no sockets, files or GL. ``server`` converts them
to and from the ``footfall.v1`` protobuf messages; ``viewer`` draws them.

Frames and units: world frame, SI units, z up (SPEC conventions). Quaternions
are unit, scalar first ``(w, x, y, z)``, Hamilton convention, active rotation
from the segment frame to the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FOOT_NAMES: tuple[str, str] = ("left", "right")
PLAN_STATUSES: tuple[str, ...] = ("feasible", "fallback", "captured", "none")
METHODS: tuple[str, ...] = ("cps", "cps-fixed", "capture-point", "procedural")


@dataclass(frozen=True)
class Skeleton:
    """Static description of one avatar's body, sent on join and on request.

    Attributes:
        segment_names: Name of each segment, e.g. ``"pelvis"``, ``"left_thigh"``.
        parents: Index of each segment's parent segment, ``-1`` for the root.
        distal_offsets: ``(S, 3)`` vector from a segment's origin (its proximal
            joint) to its distal end, in the segment frame, in m. The viewer
            draws segment ``k`` from its origin to
            ``origin + R_k @ distal_offsets[k]``.
        radii: ``(S,)`` drawing radius of each segment, in m.
        lengths: ``(S,)`` segment lengths, in m (norms of ``distal_offsets``).
        masses: ``(S,)`` segment masses, in kg.
        joint_names: Name of each scalar degree of freedom of ``joint_angles``.
        height_m: User height, in m.
        mass_kg: User mass, in kg.
        colour: RGB in [0, 1].
    """

    segment_names: tuple[str, ...]
    parents: tuple[int, ...]
    distal_offsets: np.ndarray
    radii: np.ndarray
    lengths: np.ndarray
    masses: np.ndarray
    joint_names: tuple[str, ...]
    height_m: float
    mass_kg: float
    colour: tuple[float, float, float]


@dataclass(frozen=True)
class FootState:
    """One foot's sole at a tick.

    Attributes:
        position: ``(3,)`` centre of the sole on the ground, world frame, in m.
        yaw: Heading of the foot about world z, in rad.
        in_contact: Whether the sole bears weight (a swinging foot does not).
        roll_rad: Pitch of the sole off the flat, in rad: > 0 rolled onto its
            ball (heel up: a push-off), < 0 onto its heel (toes up), 0 flat.
            A sole in contact and rolled bears weight but is not flat on the
            ground. It is the gait's (the pre-swing push-off), as position and
            yaw are: the body may roll a sole its leg cannot reach flat
            further, and the pose shows it.
    """

    position: np.ndarray
    yaw: float
    in_contact: bool
    roll_rad: float = 0.0


@dataclass(frozen=True)
class StepPlanState:
    """The current step plan as shown and sent (see ``footfall.solver.planner``).

    Attributes:
        status: One of ``PLAN_STATUSES``.
        swing_foot: ``"left"``, ``"right"`` or ``""`` when no step is planned.
        landing: ``(3,)`` planned landing point of the swing sole centre, in m.
        duration_s: Planned time from now to the contact switch, in s.
        alpha: ZMP trajectory shape parameter α in (0, 1].
        omega_i: Current ω_i, in 1/s.
        region_index: Index k of the reachable area R_k used, ``-1`` for none.
    """

    status: str = "none"
    swing_foot: str = ""
    landing: np.ndarray = field(default_factory=lambda: np.zeros(3))
    duration_s: float = 0.0
    alpha: float = 0.0
    omega_i: float = 0.0
    region_index: int = -1


@dataclass(frozen=True)
class AvatarState:
    """The full state of one avatar at one client tick.

    Attributes:
        user: User name (unique in a scene).
        session_id: Random id of the client process run, to tell restarts apart.
        sequence: Tick counter of this session, from 0, strictly increasing.
        tracking_time_s: Timestamp of the tracking sample this tick used, in s.
        send_time_s: Wall-clock time (``time.time()``) when published, in s.
        method: One of ``METHODS``.
        root_position: ``(3,)`` waist (pelvis) position, world frame, in m.
        root_orientation: ``(4,)`` waist orientation quaternion ``(w, x, y, z)``.
        joint_angles: ``(J,)`` joint angles in ``Skeleton.joint_names`` order, rad.
        segment_positions: ``(S, 3)`` world origin of every segment, in m.
        segment_orientations: ``(S, 4)`` world orientation of every segment.
        feet: Left and right foot, in ``FOOT_NAMES`` order.
        com_tracked: ``(3,)`` CoM the planner uses (the tracked waist), in m.
        com_body: ``(3,)`` whole-body CoM from the segment masses, in m.
        zmp: ``(3,)`` measured ZMP on the ground (SPEC §1), in m.
        support_polygon: ``(K, 2)`` counter-clockwise vertices of the convex hull
            of the soles in contact, horizontal world coordinates, in m.
        plan: The current step plan.
        metrics: A few live figures, e.g. ``contact_stability``, ``steps``.
        sample_time_s: Wall-clock time (``time.time()``) when the tracking
            sample of this tick reached the client, in s; 0 when not known.
            ``send_time_s - sample_time_s`` is the client's own latency.
    """

    user: str
    session_id: str
    sequence: int
    tracking_time_s: float
    send_time_s: float
    method: str
    root_position: np.ndarray
    root_orientation: np.ndarray
    joint_angles: np.ndarray
    segment_positions: np.ndarray
    segment_orientations: np.ndarray
    feet: tuple[FootState, FootState]
    com_tracked: np.ndarray
    com_body: np.ndarray
    zmp: np.ndarray
    support_polygon: np.ndarray
    plan: StepPlanState
    metrics: dict[str, float] = field(default_factory=dict)
    sample_time_s: float = 0.0


@dataclass(frozen=True)
class SceneState:
    """Everything a viewer draws: the server's aggregate of all avatars.

    Attributes:
        server_time_s: Server wall-clock time when the scene was published, in s.
        sequence: Scene counter of the server, strictly increasing.
        avatars: Latest state of each live avatar, by user name.
        skeletons: Skeleton of each live avatar, by user name.
        removed: Users removed since the previous scene (left or timed out).
    """

    server_time_s: float
    sequence: int
    avatars: dict[str, AvatarState]
    skeletons: dict[str, Skeleton]
    removed: tuple[str, ...] = ()
