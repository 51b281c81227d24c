"""The server's scene: who is live, their latest state and skeleton, liveness.

Bookkeeping only (no sockets, no parsing): the server hands in validated
messages as their encoded bytes plus the few fields it needs, and asks for
encoded scenes back (``footfall.server.wire`` concatenation: states are never
decoded and re-encoded on the way through).

Sessions: a user name belongs to one client session (``session_id``) at a
time. Another session claiming a live user is refused (``user_taken``); once
the owner has been silent for ``timeout_s`` it is removed and the name is
free. Within a session, sequence numbers must strictly increase
(``stale_sequence`` otherwise: replays and reordering).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import wire

_SCENE_AVATARS = 3
_SCENE_SKELETONS = 4
_SCENE_REMOVED = 5


@dataclass
class Avatar:
    """One live session as the server sees it.

    Attributes:
        user: User name.
        session_id: Client session owning the name.
        identity: ZeroMQ routing id of the client's latest connection.
        last_sequence: Highest accepted sequence, -1 before the first state.
        last_seen_s: Monotonic time of the last accepted message, in s.
        state: Encoded latest ``AvatarState`` (``None`` before the first).
        skeleton: Encoded ``Skeleton`` (``None`` until the client sent it).
        segment_count: ``S`` of the skeleton.
        joint_count: ``J`` of the skeleton.
        accepted: Accepted states.
        skeleton_requested_s: Monotonic time of the last skeleton request.
        receipts: Monotonic times of the latest accepted states (rate).
    """

    user: str
    session_id: str
    identity: bytes
    last_sequence: int = -1
    last_seen_s: float = 0.0
    state: bytes | None = None
    skeleton: bytes | None = None
    segment_count: int | None = None
    joint_count: int | None = None
    accepted: int = 0
    skeleton_requested_s: float = -1e9
    receipts: deque[float] = field(default_factory=lambda: deque(maxlen=200))

    @property
    def visible(self) -> bool:
        """Whether viewers see it: it has both a state and a skeleton."""
        return self.state is not None and self.skeleton is not None

    def rate_hz(self, now_s: float) -> float:
        """Accepted states per second over the recent receipts (0 when stale)."""
        if len(self.receipts) < 2 or now_s - self.receipts[-1] > 2.0:
            return 0.0
        span = self.receipts[-1] - self.receipts[0]
        return (len(self.receipts) - 1) / span if span > 0 else 0.0


class Scene:
    """Every live avatar, keyed by user.

    Args:
        timeout_s: Silence after which an avatar is removed, in s.
        skeleton_request_interval_s: Least time between two skeleton
            requests to one session, in s.
        max_avatars: Most avatars at once (bounds the memory a flood of
            made-up users can take).
    """

    def __init__(
        self,
        timeout_s: float = 1.0,
        skeleton_request_interval_s: float = 0.25,
        max_avatars: int = 256,
    ) -> None:
        if not timeout_s > 0:
            raise ValueError(f"timeout_s: expected > 0, got {timeout_s}")
        if max_avatars < 1:
            raise ValueError(f"max_avatars: expected >= 1, got {max_avatars}")
        self.max_avatars = max_avatars
        self.timeout_s = timeout_s
        self.skeleton_request_interval_s = skeleton_request_interval_s
        self.avatars: dict[str, Avatar] = {}
        self._removed: list[str] = []
        self._new_skeletons: set[str] = set()
        self._reshaped: set[str] = set()

    def claim(self, user: str, session_id: str, identity: bytes, now_s: float) -> Avatar | None:
        """The session's avatar, created when the name is free; ``None`` if taken.

        A name is taken when another session owns it and was heard from
        within ``timeout_s``; a silent owner is replaced (and reported as
        removed). ``None`` too for a new user when the scene is full.
        """
        avatar = self.avatars.get(user)
        if avatar is not None and avatar.session_id != session_id:
            if now_s - avatar.last_seen_s <= self.timeout_s:
                return None
            self._remove(user)
            avatar = None
        if avatar is None:
            if len(self.avatars) >= self.max_avatars:
                return None
            avatar = Avatar(user=user, session_id=session_id, identity=identity, last_seen_s=now_s)
            self.avatars[user] = avatar
        avatar.identity = identity
        return avatar

    def accept_state(self, avatar: Avatar, sequence: int, state: bytes, now_s: float) -> bool:
        """Store a validated state; ``False`` (nothing stored) when its sequence is stale."""
        if sequence <= avatar.last_sequence:
            return False
        avatar.last_sequence = sequence
        avatar.state = state
        avatar.last_seen_s = now_s
        avatar.accepted += 1
        avatar.receipts.append(now_s)
        return True

    def accept_skeleton(
        self, avatar: Avatar, skeleton: bytes, segment_count: int, joint_count: int, now_s: float
    ) -> None:
        """Store a validated skeleton (announced to viewers with the next full scene).

        A skeleton of another shape (segment or joint count) makes the stored
        state meaningless: the avatar leaves the scene, and viewers are told
        so with the next full scene, until a state of the new shape arrives;
        it then comes back with its new skeleton.
        """
        if skeleton != avatar.skeleton:
            self._new_skeletons.add(avatar.user)
        if segment_count != avatar.segment_count or joint_count != avatar.joint_count:
            if avatar.visible and avatar.user not in self._removed:
                self._removed.append(avatar.user)
            if avatar.skeleton is not None:
                self._reshaped.add(avatar.user)
            avatar.state = None  # the old state no longer matches the body
        avatar.skeleton = skeleton
        avatar.segment_count = segment_count
        avatar.joint_count = joint_count
        avatar.last_seen_s = now_s

    def may_update(self, avatar: Avatar) -> bool:
        """Whether this avatar's states may go out in update scenes.

        Not after a skeleton of another shape, until a full scene has carried
        it: a viewer would pair the new states with the old skeleton. (Before
        the first skeleton, viewers simply skip states they have no skeleton for.)
        """
        return avatar.user not in self._reshaped

    def touch(self, avatar: Avatar, now_s: float) -> None:
        """A heartbeat: the session is alive."""
        avatar.last_seen_s = now_s

    def wants_skeleton(self, avatar: Avatar, now_s: float) -> bool:
        """Whether to ask this session for its skeleton now (rate-limited)."""
        if avatar.skeleton is not None:
            return False
        if now_s - avatar.skeleton_requested_s < self.skeleton_request_interval_s:
            return False
        avatar.skeleton_requested_s = now_s
        return True

    def expire(self, now_s: float) -> list[str]:
        """Remove avatars silent for longer than ``timeout_s``; their users."""
        silent = [
            user
            for user, avatar in self.avatars.items()
            if now_s - avatar.last_seen_s > self.timeout_s
        ]
        for user in silent:
            self._remove(user)
        return silent

    def _remove(self, user: str) -> None:
        avatar = self.avatars.pop(user)
        self._new_skeletons.discard(user)
        self._reshaped.discard(user)
        if avatar.visible:
            self._removed.append(user)

    def full_scene(self, server_time_s: float, sequence: int, keyframe: bool) -> bytes:
        """Encode the full ``SceneState`` of every visible avatar.

        Args:
            server_time_s: Wall-clock time stamped on the scene, in s.
            sequence: Scene counter.
            keyframe: Carry every skeleton (a viewer joined, or periodically);
                otherwise only skeletons new since the previous full scene.

        Returns:
            The encoded scene; removals and new skeletons are then cleared.
        """
        visible = [avatar for avatar in self.avatars.values() if avatar.visible]
        skeletons = [
            avatar.skeleton for avatar in visible if keyframe or avatar.user in self._new_skeletons
        ]
        parts = [
            wire.double_field(1, server_time_s),
            wire.varint_field(2, sequence),
            wire.repeated_length_fields(_SCENE_AVATARS, (a.state for a in visible)),  # type: ignore[misc]
            wire.repeated_length_fields(_SCENE_SKELETONS, skeletons),  # type: ignore[arg-type]
            wire.repeated_length_fields(_SCENE_REMOVED, (u.encode() for u in self._removed)),
            wire.varint_field(6, pb.SCENE_KIND_FULL),
        ]
        if keyframe:
            parts.append(wire.varint_field(7, 1))
        self._removed.clear()
        self._new_skeletons.difference_update(avatar.user for avatar in visible)
        self._reshaped.difference_update(avatar.user for avatar in visible)
        return b"".join(parts)


def update_scene(server_time_s: float, sequence: int, states: list[bytes]) -> bytes:
    """Encode an update ``SceneState`` carrying ``states`` in arrival order."""
    return b"".join(
        (
            wire.double_field(1, server_time_s),
            wire.varint_field(2, sequence),
            wire.repeated_length_fields(_SCENE_AVATARS, states),
            wire.varint_field(6, pb.SCENE_KIND_UPDATE),
        )
    )
