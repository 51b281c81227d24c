"""Live tracking: ART DTrack2 ASCII datagrams over UDP (SPEC §9).

``open_source("dtrack://HOST:PORT?head=1&left_hand=2&right_hand=3&waist=0")``
listens on that UDP address (``0.0.0.0`` for every interface, port ``0``
for an ephemeral one, see ``DTrackSource.address``). One datagram is one
tracker frame, one record per line::

    fr 21753
    ts 39596.024831
    6d 2 [0 1.000][326.8 -187.2 109.6 -160.47 -3.69 -7.09][b0 b1 ... b8] [1 -1.0][...][...]

``fr``: frame counter; ``ts``: timestamp in s; ``6d``: the number of
bodies, then per body ``[id quality][sx sy sz η θ φ][b0 … b8]`` with the
position in mm, three redundant Euler angles (ignored) and the rotation
matrix column-wise (``b0 b1 b2`` is its first column: the body's x axis in
room coordinates). ``quality < 0`` means not tracked; ids count from 0.
Other lines (``6dcal``, ``6df2``, ``6dmt``, ``3d``, ``gl``, ``gt``, ...)
are skipped; a malformed datagram is counted and skipped.

Configuration: ``body_map`` (or the spec's query) maps parts to body ids,
default ``DEFAULT_BODIES`` (waist 0, head 1, left hand 2, right hand 3).
The room frame is Z up (DTrack2's default room calibration); ``up=y`` maps
a Y-up room (``(x, y, z) -> (x, -z, y)``). Each body's own axes should be
calibrated as the part frames of ``footfall.client.tracking`` (x forward, y left,
z up when the operator stands upright; hands in the palms-down T-pose).

Timing, repair, stalls and clock restarts are those of every live source
(``footfall.client.sources.live``): ``frames()`` ticks at ``rate_hz`` on the
wall clock, drains the socket every tick, repairs each new sample (DTrack
``ts`` orders them), extrapolates the newest pose for a bounded time and
flags ``STALLED`` / ``LOST`` when datagrams stop.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from footfall.client.sources.live import (
    BodyPose,
    LiveSource,
    TrackerSample,
    axis_change,
    bind_udp,
    body_ids,
    replay,
)
from footfall.client.sources.repair import RepairConfig
from footfall.client.tracking import TrackingRecording

DEFAULT_BODIES: dict[str, int] = {"pelvis": 0, "head": 1, "left_hand": 2, "right_hand": 3}
"""Default DTrack body id of each tracked part."""

_BLOCK = re.compile(r"\[([^\[\]]*)\]")


@dataclass(frozen=True)
class DTrackBody:
    """One ``6d`` body of a datagram, in room coordinates.

    Attributes:
        quality: Tracking quality (< 0: not tracked).
        position_m: ``(3,)`` position, in m.
        rotation: ``(3, 3)`` rotation matrix, body frame to room.
    """

    quality: float
    position_m: np.ndarray
    rotation: np.ndarray

    @property
    def tracked(self) -> bool:
        """Whether DTrack tracked it (quality >= 0)."""
        return self.quality >= 0


@dataclass(frozen=True)
class DTrackFrame:
    """The content of one datagram that matters here.

    Attributes:
        frame_number: ``fr`` counter, or -1 when absent.
        timestamp_s: ``ts`` in s, or NaN when absent.
        bodies: ``6d`` bodies by id.
    """

    frame_number: int
    timestamp_s: float
    bodies: dict[int, DTrackBody] = field(default_factory=dict)


def parse_datagram(data: bytes | str) -> DTrackFrame:
    """Parse one DTrack2 ASCII datagram (pure function).

    Raises:
        ValueError: When an ``fr``, ``ts`` or ``6d`` line is malformed.
    """
    text = data.decode("ascii", errors="replace") if isinstance(data, bytes) else data
    frame_number = -1
    timestamp = float("nan")
    bodies: dict[int, DTrackBody] = {}
    for raw_line in text.splitlines():
        line = raw_line.strip()
        if not line:
            continue
        kind, _, rest = line.partition(" ")
        try:
            if kind == "fr":
                frame_number = int(rest.split()[0])
            elif kind == "ts":
                timestamp = float(rest.split()[0])
            elif kind == "6d":
                count = int(rest.split(maxsplit=1)[0])
                blocks = _BLOCK.findall(rest)
                if len(blocks) != 3 * count:
                    raise ValueError(
                        f"6d: expected {3 * count} [..] blocks for {count} bodies, "
                        f"got {len(blocks)}"
                    )
                for k in range(count):
                    head = blocks[3 * k].split()
                    pose = [float(v) for v in blocks[3 * k + 1].split()]
                    matrix = [float(v) for v in blocks[3 * k + 2].split()]
                    if len(head) < 2 or len(pose) != 6 or len(matrix) != 9:
                        raise ValueError("6d: expected [id quality][6 numbers][9 numbers]")
                    rotation = np.array(matrix).reshape(3, 3).T  # column-wise
                    bodies[int(head[0])] = DTrackBody(
                        float(head[1]), np.array(pose[:3]) / 1000.0, rotation
                    )
        except (ValueError, IndexError) as error:
            raise ValueError(f"malformed DTrack line {line[:60]!r}: {error}") from None
    return DTrackFrame(frame_number, timestamp, bodies)


def format_datagram(
    frame_number: int,
    timestamp_s: float | None,
    bodies: Mapping[int, tuple[float, np.ndarray, np.ndarray]],
) -> bytes:
    """Write a DTrack2 ASCII datagram (for tests and simulators).

    Args:
        frame_number: ``fr`` counter.
        timestamp_s: ``ts`` in s, or ``None`` to omit the line.
        bodies: id -> (quality, position (3,) in m, rotation (3, 3) body to room).
    """
    lines = [f"fr {frame_number}"]
    if timestamp_s is not None:
        lines.append(f"ts {timestamp_s:.6f}")
    lines.append(f"6dcal {len(bodies)}")
    blocks = []
    for body_id, (quality, position, rotation) in sorted(bodies.items()):
        millimetres = 1000.0 * np.asarray(position, dtype=float)
        columns = np.asarray(rotation, dtype=float).T.ravel()
        blocks.append(
            f"[{body_id} {quality:.3f}]"
            f"[{' '.join(f'{v:.3f}' for v in millimetres)} 0.0000 0.0000 0.0000]"
            f"[{' '.join(f'{v:.6f}' for v in columns)}]"
        )
    lines.append(f"6d {len(bodies)} " + " ".join(blocks))
    return ("\r\n".join(lines) + "\r\n").encode("ascii")


def send_recording(
    recording: TrackingRecording,
    address: tuple[str, int],
    *,
    body_map: Mapping[str, object] | None = None,
    realtime: bool = True,
    stop: threading.Event | None = None,
) -> int:
    """Replay a recording as DTrack2 datagrams to ``address`` (a tracker simulator).

    Each sample becomes one datagram (``fr`` = sample index, ``ts`` = sample
    time); a part that is NaN is sent with quality -1; a missing quaternion
    is sent as the identity. Room Z up.

    Args:
        recording: What to send.
        address: UDP (host, port) of the listening client.
        body_map: Part (or ``waist``) to body id, over ``DEFAULT_BODIES``.
        realtime: Pace the datagrams to the recording's times.
        stop: Set it to end the replay early.

    Returns:
        The number of datagrams sent.
    """
    ids = body_ids(body_map, DEFAULT_BODIES)
    untracked = (-1.0, np.zeros(3), np.eye(3))

    def encode(index: int, time_s: float, poses: dict[str, BodyPose | None]) -> bytes:
        bodies = {
            ids[part]: untracked if pose is None else (1.0, pose.position_m, pose.rotation)
            for part, pose in poses.items()
        }
        return format_datagram(index, time_s, bodies)

    return replay(recording, address, encode, realtime=realtime, stop=stop)


class DTrackSource(LiveSource):
    """A ``FrameSource`` reading DTrack2 ASCII datagrams from a UDP socket.

    ``DTrackSource.from_spec("dtrack://HOST:PORT[?head=1&left_hand=2&right_hand=3&waist=0&up=z&wait=S]")``
    opens one from a spec.

    Args:
        host: Address to listen on.
        port: UDP port (0: ephemeral).
        rate_hz: Tick rate of ``frames()``, in Hz.
        body_map: Part (or ``waist``) to DTrack body id, over ``DEFAULT_BODIES``.
        repair: Repair thresholds.
        up: ``"z"`` (room Z up) or ``"y"``.
        wait_timeout_s: Longest wait for the first usable datagram before
            ``frames()`` raises ``TimeoutError`` (``None``: wait until closed).
    """

    SCHEME = "dtrack"
    DATAGRAM = "DTrack datagram"
    BODY = "body"

    def __init__(
        self,
        host: str = "0.0.0.0",
        port: int = 5000,
        *,
        rate_hz: float = 100.0,
        body_map: Mapping[str, object] | None = None,
        repair: RepairConfig | None = None,
        up: str = "z",
        wait_timeout_s: float | None = None,
    ) -> None:
        super().__init__(
            lambda: bind_udp(self.SCHEME, host, port),
            body_ids=body_ids(body_map, DEFAULT_BODIES),
            rate_hz=rate_hz,
            repair=repair,
            room_from_tracker=axis_change(up),
            wait_timeout_s=wait_timeout_s,
        )

    def _decode(self, data: bytes) -> TrackerSample:
        frame = parse_datagram(data)
        return TrackerSample.of_bodies(frame.timestamp_s, frame.bodies)
