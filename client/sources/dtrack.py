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

Timing: ``frames()`` ticks at ``rate_hz`` on the wall clock (it always
paces; a live source has no "as fast as possible"). It waits for the first
datagram in which the waist is tracked, then at every tick drains the
socket, repairs every new sample (``SampleRepairer``: DTrack ``ts`` orders
samples, so repeated or slightly backward timestamps are dropped and
flagged ``TIME``, while a jump back by more than ``CLOCK_RESET_S`` (tracker
restarted, midnight wrap) re-bases the time line; untracked bodies and
jumps are held or extrapolated) and yields the newest pose, extrapolated
linearly from the last two samples for at most
``RepairConfig.extrapolate_max_s`` after it arrived. No datagram for
longer than ``stall_gap_s`` flags ``STALLED`` (the pose is held), longer
than ``hold_max_s`` also ``LOST``. Frame times start at 0 with the first
frame and advance by ``1 / rate_hz``.
"""

from __future__ import annotations

import re
import select
import socket
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from urllib.parse import parse_qsl, urlsplit

import numpy as np

from footfall.client.sources.repair import FLAG_NAMES, RepairConfig, SampleRepairer, flag_counts
from footfall.client.sources.rotations import matrix_from_quaternion, quaternion_from_matrix
from footfall.client.tracking import (
    PELVIS,
    TRACKED_PARTS,
    TRUTH_PARTS,
    FrameFlag,
    TrackingFrame,
    TrackingRecording,
)

DEFAULT_BODIES: dict[str, int] = {"pelvis": 0, "head": 1, "left_hand": 2, "right_hand": 3}
"""Default DTrack body id of each tracked part."""

MAX_DATAGRAM = 65536

CLOCK_RESET_S = 1.0
"""A ``ts`` this far behind the last accepted sample is a restarted (or, at
midnight, wrapped) tracker clock, not a late datagram: the time line is
continued from there (flagged ``TIME``, counted in ``clock_resets``)."""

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
    ids = _body_ids(body_map)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    start = time.monotonic()
    sent = 0
    try:
        for index, time_s in enumerate(recording.times.tolist()):
            if stop is not None and stop.is_set():
                break
            if realtime:
                delay = start + (time_s - float(recording.times[0])) - time.monotonic()
                if delay > 0:
                    if stop is not None:
                        if stop.wait(delay):
                            break
                    else:
                        time.sleep(delay)
            bodies = {}
            for p, part in enumerate(TRACKED_PARTS):
                position = recording.positions[index, p]
                q = recording.orientations[index, p]
                rotation = matrix_from_quaternion(q) if np.isfinite(q).all() else np.eye(3)
                tracked = bool(np.isfinite(position).all())
                bodies[ids[part]] = (
                    1.0 if tracked else -1.0,
                    position if tracked else np.zeros(3),
                    rotation,
                )
            sender.sendto(format_datagram(index, time_s, bodies), address)
            sent += 1
    finally:
        sender.close()
    return sent


def _body_ids(body_map: Mapping[str, object] | None) -> dict[str, int]:
    ids = dict(DEFAULT_BODIES)
    for part, value in (body_map or {}).items():
        key = "pelvis" if part == "waist" else part
        if key not in TRACKED_PARTS:
            raise ValueError(
                f"body_map: expected parts among {', '.join(TRACKED_PARTS)} or waist, got {part!r}"
            )
        try:
            body_id = int(str(value))
        except ValueError:
            raise ValueError(
                f"body_map[{part!r}]: expected a body id >= 0, got {value!r}"
            ) from None
        if body_id < 0:
            raise ValueError(f"body_map[{part!r}]: expected a body id >= 0, got {value!r}")
        ids[key] = body_id
    return ids


class DTrackSource:
    """A ``FrameSource`` reading DTrack2 ASCII datagrams from a UDP socket.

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
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz: expected a finite value > 0, got {rate_hz!r}")
        if up not in ("y", "z"):
            raise ValueError(f"up: expected 'y' or 'z', got {up!r}")
        if wait_timeout_s is not None and not 0.0 <= wait_timeout_s < np.inf:
            raise ValueError(
                f"wait: expected a finite number of seconds >= 0, got {wait_timeout_s!r}"
            )
        self._ids = _body_ids(body_map)
        self._rate_hz = float(rate_hz)
        self._repair = repair or RepairConfig()
        self._axis_change = (
            np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
            if up == "y"
            else np.eye(3)
        )
        self._wait_timeout_s = wait_timeout_s
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._socket.bind((host, port))
        except OSError as error:
            self._socket.close()
            raise ValueError(f"dtrack://{host}:{port}: cannot listen there ({error})") from None
        self._socket.setblocking(False)
        self._closed = False
        self._repairer = SampleRepairer(self._repair)
        self._counts = {"datagrams": 0, "malformed": 0, "clock_resets": 0}
        self._time_offset = 0.0
        self._flag_totals = flag_counts(np.zeros(0, dtype=np.int64))
        self._latest: tuple[np.ndarray, np.ndarray] | None = None
        self._previous_position: np.ndarray | None = None
        self._sample_times = (np.nan, np.nan)
        self._arrival = -np.inf
        self._pending_flags = 0

    @classmethod
    def from_spec(
        cls,
        spec: str,
        *,
        rate_hz: float = 100.0,
        body_map: Mapping[str, object] | None = None,
        repair: RepairConfig | None = None,
    ) -> DTrackSource:
        """Open ``dtrack://HOST:PORT[?head=1&left_hand=2&right_hand=3&waist=0&up=z&wait=S]``.

        Raises:
            ValueError: On a malformed address or option.
        """
        parts = urlsplit(spec)
        try:
            port = parts.port
        except ValueError:
            port = None
        if parts.scheme != "dtrack" or not parts.hostname or port is None:
            raise ValueError(f"spec: expected dtrack://HOST:PORT, got {spec!r}")
        query = dict(parse_qsl(parts.query, keep_blank_values=True))
        up = query.pop("up", "z")
        wait = query.pop("wait", None)
        mapping: dict[str, object] = dict(query)
        mapping.update(body_map or {})
        try:
            wait_s = None if wait is None else float(wait)
        except ValueError:
            raise ValueError(f"wait: expected a number of seconds, got {wait!r}") from None
        return cls(
            parts.hostname,
            port,
            rate_hz=rate_hz,
            body_map=mapping,
            repair=repair,
            up=up,
            wait_timeout_s=wait_s,
        )

    @property
    def name(self) -> str:
        """``dtrack://HOST:PORT`` of the socket."""
        host, port = self.address
        return f"dtrack://{host}:{port}"

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port)."""
        host, port = self._socket.getsockname()[:2]
        return str(host), int(port)

    @property
    def rate_hz(self) -> float:
        """Tick rate, in Hz."""
        return self._rate_hz

    @property
    def stats(self) -> dict[str, int]:
        """Counters: frames and repairs by kind, datagrams, malformed, clock resets, drops."""
        stats = dict(self._flag_totals)
        stats.update(self._counts)
        stats["dropped_samples"] = self._repairer.counters.dropped
        return stats

    def recording(self) -> None:
        """A live source has no whole recording."""
        return None

    def close(self) -> None:
        """Close the socket; a running ``frames()`` ends at its next tick."""
        self._closed = True
        self._socket.close()

    def _ingest(self, data: bytes, arrival: float) -> None:
        self._counts["datagrams"] += 1
        try:
            frame = parse_datagram(data)
        except ValueError:
            self._counts["malformed"] += 1
            return
        positions = np.full((len(TRACKED_PARTS), 3), np.nan)
        orientations = np.full((len(TRACKED_PARTS), 4), np.nan)
        for p, part in enumerate(TRACKED_PARTS):
            body = frame.bodies.get(self._ids[part])
            if body is None or body.quality < 0:
                continue
            positions[p] = self._axis_change @ body.position_m
            orientations[p] = quaternion_from_matrix(self._axis_change @ body.rotation)
        raw_time = frame.timestamp_s if np.isfinite(frame.timestamp_s) else arrival
        if self._latest is None and not np.isfinite(positions[PELVIS]).all():
            return  # wait for a first sample with the waist
        sample_time = raw_time + self._time_offset
        last_time = self._repairer.last_time
        if np.isfinite(last_time) and sample_time < last_time - CLOCK_RESET_S:
            # The tracker's clock restarted (or ts wrapped at midnight): continue the time line.
            period = self._sample_times[1] - self._sample_times[0]
            if not (np.isfinite(period) and period > 0):
                period = 1.0 / self._rate_hz
            self._time_offset = last_time + period - raw_time
            sample_time = raw_time + self._time_offset
            self._pending_flags |= FrameFlag.TIME
            self._counts["clock_resets"] += 1
        result = self._repairer.push(sample_time, positions, orientations)
        if result is None:
            self._pending_flags |= self._repairer.take_pending_flags()
            return
        repaired_positions, repaired_orientations, flags = result
        self._pending_flags |= flags
        self._previous_position = None if self._latest is None else self._latest[0]
        self._sample_times = (self._sample_times[1], sample_time)
        self._latest = (repaired_positions, repaired_orientations)
        self._arrival = arrival

    def _drain(self, timeout_s: float) -> None:
        deadline = time.monotonic() + max(timeout_s, 0.0)
        while not self._closed:
            remaining = deadline - time.monotonic()
            try:
                readable, _, _ = select.select([self._socket], [], [], max(remaining, 0.0))
            except (OSError, ValueError):
                return
            if not readable:
                return
            while True:
                try:
                    data = self._socket.recv(MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    return
                self._ingest(data, time.monotonic())
            if remaining <= 0:
                return

    def _frame(self, now: float, time_s: float) -> TrackingFrame:
        if self._latest is None:
            raise RuntimeError("DTrackSource._frame before the first sample")
        positions, orientations = self._latest
        config = self._repair
        flags = self._pending_flags
        self._pending_flags = 0
        since = now - self._arrival
        positions = positions.copy()
        previous = self._previous_position
        period = self._sample_times[1] - self._sample_times[0]
        if previous is not None and np.isfinite(period) and 0 < period <= config.stall_gap_s:
            horizon = min(since, config.extrapolate_max_s)
            with np.errstate(invalid="ignore"):
                positions += (positions - previous) / period * horizon
        if since > config.stall_gap_s:
            flags |= FrameFlag.STALLED
        if since > config.hold_max_s:
            flags |= FrameFlag.LOST
        self._flag_totals["frames"] += 1
        if flags:
            self._flag_totals["bad_frames"] += 1
        for bit, name in FLAG_NAMES.items():
            if flags & bit:
                self._flag_totals[name] += 1
        return TrackingFrame(
            time_s,
            positions,
            orientations.copy(),
            np.full((len(TRUTH_PARTS), 3), np.nan),
            flags,
        )

    def frames(self) -> Iterator[TrackingFrame]:
        """Frames at ``rate_hz`` on the wall clock, from the first datagram with the waist.

        Raises:
            TimeoutError: When no usable datagram came within ``wait_timeout_s``.
        """
        started = time.monotonic()
        while self._latest is None:
            if self._closed:
                return
            if (
                self._wait_timeout_s is not None
                and time.monotonic() - started > self._wait_timeout_s
            ):
                raise TimeoutError(
                    f"{self.name}: no DTrack datagram with the waist (body "
                    f"{self._ids['pelvis']}) within {self._wait_timeout_s} s"
                )
            self._drain(0.05)
        period = 1.0 / self._rate_hz
        start = time.monotonic()
        tick = 0
        while not self._closed:
            due = start + tick * period
            now = time.monotonic()
            if now - due > period:  # the consumer fell behind: skip the missed ticks
                tick = int((now - start) / period)
                due = start + tick * period
            self._drain(due - now)
            if self._closed:
                return
            yield self._frame(time.monotonic(), tick * period)
            tick += 1
