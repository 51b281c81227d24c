"""Motion-to-photon: how long after a tracking sample a frame shows it, split per stage.

Bookkeeping only (no sockets, no OpenGL), shared by the viewer, the probe
and ``footfall bench latency``: the subscriber reports every state it
receives (``received``), the renderer every finished frame and the states it
drew (``drawn``; the probe, which draws nothing, "draws" each on receipt).
Each state carries the client's wall-clock stamps (``sample_time_s``: the
sample reached the client; ``send_time_s``: published) and arrives in a
scene message stamped by the server (``server_time_s``: the update was
forwarded, or the full scene published). Every stamp is
``time.time()`` of the machine it was taken on: across machines the split is
only as good as their clock synchronisation; on one machine it is exact.

Stages of a drawn state, in ms: ``tracking_to_publish`` (the client's tick),
``publish_to_server`` (to the server's forward of it), ``server_to_viewer``
(to its receipt by the viewer) and ``receipt_to_frame`` (to the end of the
first frame that shows it: for an offscreen viewer, its pixels read back);
``motion_to_photon`` is their sum. A state superseded before any frame drew
it is counted, not timed (its motion shows in the newer one).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

STAGES = (
    "tracking_to_publish",
    "publish_to_server",
    "server_to_viewer",
    "receipt_to_frame",
    "motion_to_photon",
)
"""The figures of ``LatencyTracker.summary``, in pipeline order."""


class _Drawn(Protocol):
    @property
    def session_id(self) -> str: ...

    @property
    def sequence(self) -> int: ...


class _Received(_Drawn, Protocol):
    @property
    def user(self) -> str: ...

    @property
    def sample_time_s(self) -> float: ...

    @property
    def send_time_s(self) -> float: ...


def percentiles(values_ms: np.ndarray) -> dict[str, float | int]:
    """``samples``, ``p50_ms``, ``p99_ms``, ``max_ms`` of a 1-D array (NaN when empty)."""
    if values_ms.size == 0:
        return {"samples": 0, "p50_ms": float("nan"), "p99_ms": float("nan"),
                "max_ms": float("nan")}  # fmt: skip
    p50, p99 = np.percentile(values_ms, [50, 99])
    return {
        "samples": int(values_ms.size),
        "p50_ms": round(float(p50), 3),
        "p99_ms": round(float(p99), 3),
        "max_ms": round(float(values_ms.max()), 3),
    }


class LatencyTracker:
    """Times every drawn state from its tracking sample to the frame that shows it.

    Args:
        capacity: Most drawn states kept (beyond, the oldest are dropped).
    """

    def __init__(self, capacity: int = 1_000_000) -> None:
        self.capacity = capacity
        self._latest: dict[str, tuple[str, int]] = {}
        self._pending: dict[str, tuple[str, int, float, float, float, float]] = {}
        self._users: dict[str, int] = {}
        self._rows: list[tuple[int, float, float, float, float, float]] = []
        self.superseded = 0

    def received(
        self,
        user: str,
        session_id: str,
        sequence: int,
        sample_time_s: float,
        send_time_s: float,
        server_time_s: float,
        receipt_s: float,
    ) -> None:
        """A state arrived (full scenes repeat the latest: only its first receipt counts)."""
        latest = self._latest.get(user)
        if latest is not None and latest[0] == session_id and sequence <= latest[1]:
            return
        self._latest[user] = (session_id, sequence)
        if user in self._pending:
            self.superseded += 1
        self._pending[user] = (
            session_id, sequence, sample_time_s, send_time_s, server_time_s, receipt_s
        )

    def observe(self, state: _Received, server_time_s: float, receipt_s: float) -> None:
        """``received`` for a state message (an ``AvatarState`` or its view) as it arrived."""
        self.received(
            state.user, state.session_id, state.sequence, state.sample_time_s,
            state.send_time_s, server_time_s, receipt_s,
        )  # fmt: skip

    def drawn(self, avatars: Mapping[str, _Drawn], frame_done_s: float) -> None:
        """A frame that drew ``avatars`` (user -> its state) finished at ``frame_done_s``."""
        pending = self._pending
        for user, state in avatars.items():
            waiting = pending.get(user)
            if waiting is None or waiting[0] != state.session_id or waiting[1] != state.sequence:
                continue
            del pending[user]
            index = self._users.setdefault(user, len(self._users))
            self._rows.append((index, *waiting[2:], frame_done_s))
        if len(self._rows) > self.capacity:
            del self._rows[: len(self._rows) - self.capacity]

    def stages(self) -> tuple[list[str], np.ndarray, dict[str, np.ndarray]]:
        """Users, the user index of every timed state, and each stage's values (ms)."""
        rows = np.array(self._rows, dtype=float).reshape(-1, 6)
        sample, send, server, receipt, frame = rows[:, 1:].T
        start = np.where(sample > 0.0, sample, send)  # a source without sample stamps
        values = {
            "tracking_to_publish": np.where(sample > 0.0, send - sample, np.nan),
            "publish_to_server": server - send,
            "server_to_viewer": receipt - server,
            "receipt_to_frame": frame - receipt,
            "motion_to_photon": frame - start,
        }
        return (
            list(self._users),
            rows[:, 0].astype(int),
            {name: value * 1000.0 for name, value in values.items()},
        )

    def summary(self) -> dict[str, Any]:
        """Percentiles of every stage, overall and per user, and the counts."""
        users, index, values = self.stages()
        overall = {name: percentiles(value[~np.isnan(value)]) for name, value in values.items()}
        per_user = {}
        for k, user in enumerate(users):
            mine = index == k
            per_user[user] = {
                name: percentiles(value[mine & ~np.isnan(value)])
                for name, value in values.items()
            }
        return {
            "drawn_states": int(index.size),
            "superseded_states": self.superseded,
            "stages": overall,
            "users": per_user,
        }
