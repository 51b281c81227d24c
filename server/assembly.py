"""Rebuild complete scenes from the server's stream of full scenes and updates.

A full scene (``SCENE_KIND_FULL``) is authoritative about who is live;
updates (``SCENE_KIND_UPDATE``) bring newer states in between; skeletons
arrive once (with a new avatar, or all of them on a keyframe) and are kept
here. Shared by ``footfall.server.subscriber`` (live) and ``footfall.server.recording`` (files).
"""

from __future__ import annotations

from collections.abc import Callable

from footfall.proto.footfall.v1 import footfall_pb2 as pb
from footfall.server import codec
from footfall.state import AvatarState, SceneState, Skeleton


class SceneAssembler:
    """Merges scene messages into the latest complete ``SceneState``.

    States are kept encoded and decoded only when ``scene()`` is asked for,
    once per new state.

    Args:
        observer: Called with every state of every message and the message's
            ``server_time_s`` (latency figures); ``None`` for none.
    """

    def __init__(
        self,
        observer: Callable[[pb.AvatarState | pb.AvatarStateView, float], None] | None = None,
    ) -> None:
        self._observer = observer
        self._states: dict[str, pb.AvatarState | pb.AvatarStateView] = {}
        self._skeletons: dict[str, Skeleton] = {}
        self._skeleton_sessions: dict[str, str] = {}
        self._decoded: dict[str, tuple[str, int, AvatarState]] = {}
        self._removed: list[str] = []
        self._server_time_s = 0.0
        self._sequence = -1
        self.have_full = False
        self.changed = False

    def add(self, message: pb.SceneState | pb.SceneStateView) -> None:
        """Merge one scene message (full or update).

        The message is a parsed ``SceneState`` or, cheaper to decode, its
        wire-compatible ``SceneStateView``.

        Raises:
            ValueError: When a skeleton in it cannot be decoded (the state of
                the assembler is then unchanged apart from earlier skeletons).
        """
        for skeleton in message.skeletons:
            decoded = codec.skeleton_from_proto(skeleton)
            self._skeletons[skeleton.user] = decoded
            self._skeleton_sessions[skeleton.user] = skeleton.session_id
        if self._observer is not None:
            for state in message.avatars:
                self._observer(state, message.server_time_s)
        if message.kind == pb.SCENE_KIND_UPDATE:
            if not self.have_full:
                return
            for state in message.avatars:
                self._states[state.user] = state
        else:
            states = {state.user: state for state in message.avatars}
            for user in list(self._states):
                if user not in states and user not in self._removed:
                    self._removed.append(user)
            for user in message.removed:
                if user not in states and user not in self._removed:
                    self._removed.append(user)
            self._states = states
            for user in list(self._skeletons):
                if user not in states:
                    del self._skeletons[user]
                    self._skeleton_sessions.pop(user, None)
            for user in list(self._decoded):
                if user not in states:
                    del self._decoded[user]
            self._sequence = int(message.sequence)
            self.have_full = True
        self._server_time_s = float(message.server_time_s)
        self.changed = True

    def scene(self) -> SceneState | None:
        """The latest complete scene, ``None`` before the first full scene.

        Only avatars whose skeleton is known are in it; ``removed`` lists the
        users removed since the previous call. Resets ``changed``.

        Raises:
            ValueError: When a state cannot be decoded (wrong shapes).
        """
        if not self.have_full:
            return None
        avatars: dict[str, AvatarState] = {}
        for user, message in self._states.items():
            if user not in self._skeletons:
                continue
            cached = self._decoded.get(user)
            if (
                cached is not None
                and cached[0] == message.session_id
                and cached[1] == message.sequence
            ):
                avatars[user] = cached[2]
                continue
            if isinstance(message, pb.AvatarStateView):
                state = codec.state_from_view(message)
            else:
                state = codec.state_from_proto(message)
            self._decoded[user] = (message.session_id, message.sequence, state)
            avatars[user] = state
        removed = tuple(user for user in self._removed if user not in avatars)
        self._removed.clear()
        self.changed = False
        return SceneState(
            server_time_s=self._server_time_s,
            sequence=self._sequence,
            avatars=avatars,
            skeletons={user: self._skeletons[user] for user in avatars},
            removed=removed,
        )
