"""The core every live UDP tracker source shares (DTrack2, NatNet).

A tracker sends one datagram per frame. A ``LiveSource`` subclass opens the
socket and turns one datagram into a ``TrackerSample`` (``_decode``: its
timestamp and the bodies tracked in it, in the tracker's room frame); this
module does the rest, the same for every tracker:

* the body ids of the four tracked parts (``body_ids``), the room's up axis
  (``axis_change``) and the spec ``SCHEME://HOST:PORT?...`` (``parse_live_spec``);
* ``frames()``, which ticks at ``rate_hz`` on the wall clock. It waits for the
  first datagram in which the waist is tracked, then at every tick drains the
  socket, repairs every new sample (``SampleRepairer``: the tracker's
  timestamp orders samples, so repeated or slightly backward timestamps are
  dropped and flagged ``TIME``, while a jump back by more than
  ``CLOCK_RESET_S`` re-bases the time line; untracked bodies and jumps are
  held or extrapolated) and yields the newest pose, extrapolated linearly
  from the last two samples for at most ``RepairConfig.extrapolate_max_s``
  after it arrived. No datagram for longer than ``stall_gap_s`` flags
  ``STALLED`` (the pose is held), longer than ``hold_max_s`` also ``LOST``.
  Frame times start at 0 with the first frame and advance by ``1 / rate_hz``;
* ``replay``, which sends a recording as one datagram per sample (a tracker
  simulator), given the tracker's encoder.

Positions in m, times in s, rotations as matrices from a body (or part) frame
to a room frame; the room of the frames is Z up (``footfall.client.tracking``).
"""

from __future__ import annotations

import select
import socket
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import ClassVar, Protocol, Self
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

MAX_DATAGRAM = 65536

CLOCK_RESET_S = 1.0
"""A timestamp this far behind the last accepted sample is a restarted (or, at
midnight, wrapped) tracker clock, not a late datagram: the time line is
continued from there (flagged ``TIME``, counted in ``clock_resets``)."""

Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""Room Z up from a Y-up room: ``(x, y, z) -> (x, -z, y)`` (a proper rotation)."""


@dataclass(frozen=True)
class BodyPose:
    """A tracked body's pose in the tracker's room frame.

    Attributes:
        position_m: ``(3,)`` position, in m.
        rotation: ``(3, 3)`` rotation matrix, body frame to the tracker's room.
    """

    position_m: np.ndarray
    rotation: np.ndarray


class TrackerBody(Protocol):
    """A body of a tracker's frame as its parser gives it, in the tracker's room frame."""

    @property
    def tracked(self) -> bool:
        """Whether the tracker tracked it in this frame."""
        ...

    @property
    def position_m(self) -> np.ndarray:
        """``(3,)`` position, in m."""
        ...

    @property
    def rotation(self) -> np.ndarray:
        """``(3, 3)`` rotation matrix, body frame to the tracker's room."""
        ...


@dataclass(frozen=True)
class TrackerSample:
    """What a live source takes from one datagram.

    Attributes:
        timestamp_s: The tracker's time of the frame, in s (NaN when the
            datagram has none: the arrival time is used).
        poses: The bodies tracked in the frame, by id (untracked ones left out).
    """

    timestamp_s: float
    poses: Mapping[int, BodyPose] = field(default_factory=dict)

    @classmethod
    def of_bodies(cls, timestamp_s: float, bodies: Mapping[int, TrackerBody]) -> TrackerSample:
        """The sample of a frame's bodies by id: the tracked ones' poses."""
        poses = {
            body_id: BodyPose(body.position_m, body.rotation)
            for body_id, body in bodies.items()
            if body.tracked
        }
        return cls(timestamp_s, poses)


@dataclass(frozen=True)
class LiveSpec:
    """A parsed ``SCHEME://HOST[:PORT]?key=value&...`` spec.

    Attributes:
        host: Address to listen on.
        port: UDP port.
        up: The ``up`` option, or ``None`` when absent.
        wait_timeout_s: The ``wait`` option in s, or ``None`` when absent.
        options: The tracker's own options that were asked for (``option_keys``).
        body_map: Every other key: part (or ``waist``) to body id.
    """

    host: str
    port: int
    up: str | None
    wait_timeout_s: float | None
    options: dict[str, str]
    body_map: dict[str, object]


def parse_live_spec(
    spec: str,
    scheme: str,
    *,
    default_port: int | None = None,
    option_keys: tuple[str, ...] = (),
) -> LiveSpec:
    """Split ``SCHEME://HOST:PORT?...`` (the port optional when ``default_port`` is given).

    Raises:
        ValueError: On another scheme, no host, a missing or bad port, or a
            ``wait`` that is no number.
    """
    form = f"{scheme}://HOST:PORT" if default_port is None else f"{scheme}://HOST[:PORT]"
    parts = urlsplit(spec)
    try:
        port = parts.port
    except ValueError:
        raise ValueError(f"spec: expected {form}, PORT in 0-65535, got {spec!r}") from None
    if port is None:
        port = default_port
    if parts.scheme != scheme or not parts.hostname or port is None:
        raise ValueError(f"spec: expected {form}, got {spec!r}")
    query = dict(parse_qsl(parts.query, keep_blank_values=True))
    up = query.pop("up", None)
    wait = query.pop("wait", None)
    try:
        wait_s = None if wait is None else float(wait)
    except ValueError:
        raise ValueError(f"wait: expected a number of seconds, got {wait!r}") from None
    options = {key: query.pop(key) for key in option_keys if key in query}
    return LiveSpec(parts.hostname, port, up, wait_s, options, dict(query))


def body_ids(
    body_map: Mapping[str, object] | None,
    defaults: Mapping[str, int] | None = None,
    *,
    id_name: str = "body id",
) -> dict[str, int]:
    """The body id of every tracked part: ``body_map`` (``waist`` for pelvis) over ``defaults``.

    ``id_name`` names the ids in the message of a part left without one.

    Raises:
        ValueError: On an unknown part, an id that is no integer >= 0, or a
            part left without an id.
    """
    ids = dict(defaults or {})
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
    missing = [("waist" if part == "pelvis" else part) for part in TRACKED_PARTS if part not in ids]
    if missing:
        raise ValueError(
            f"body_map: expected a {id_name} for each of head, left_hand, right_hand and waist, "
            f"missing {', '.join(missing)}"
        )
    return ids


def axis_change(up: str) -> np.ndarray:
    """The ``(3, 3)`` rotation from the tracker's room (``up`` ``"z"`` or ``"y"``) to Z up.

    Raises:
        ValueError: On another ``up``.
    """
    if up not in ("y", "z"):
        raise ValueError(f"up: expected 'y' or 'z', got {up!r}")
    return Y_UP_TO_Z_UP.copy() if up == "y" else np.eye(3)


def bind_udp(scheme: str, host: str, port: int) -> socket.socket:
    """A non-blocking IPv4 UDP socket bound to ``(host, port)``.

    Raises:
        ValueError: When the address cannot be bound (``SCHEME://HOST:PORT`` in the message).
    """
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise ValueError(f"{scheme}://{host}:{port}: cannot listen there ({error})") from None
    sock.setblocking(False)
    return sock


def replay(
    recording: TrackingRecording,
    address: tuple[str, int],
    encode: Callable[[int, float, dict[str, BodyPose | None]], bytes],
    *,
    realtime: bool = True,
    stop: threading.Event | None = None,
) -> int:
    """Send a recording to ``address`` as one UDP datagram per sample (a tracker simulator).

    Args:
        recording: What to send (room Z up).
        address: UDP (host, port) of the listening client.
        encode: ``(sample index, sample time in s, pose of each part or None
            where it is NaN) -> datagram``; a missing quaternion is the identity.
        realtime: Pace the datagrams to the recording's times.
        stop: Set it to end the replay early.

    Returns:
        The number of datagrams sent.
    """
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
            poses: dict[str, BodyPose | None] = {}
            for p, part in enumerate(TRACKED_PARTS):
                position = recording.positions[index, p]
                q = recording.orientations[index, p]
                rotation = matrix_from_quaternion(q) if np.isfinite(q).all() else np.eye(3)
                tracked = bool(np.isfinite(position).all())
                poses[part] = BodyPose(position.copy(), rotation) if tracked else None
            sender.sendto(encode(index, time_s, poses), address)
            sent += 1
    finally:
        sender.close()
    return sent


class LiveSource(ABC):
    """A ``FrameSource`` reading one tracker's datagrams from a UDP socket (see the module).

    Subclasses set ``SCHEME``, ``DATAGRAM`` and ``BODY`` (words of the
    messages) and implement ``_decode``.

    Args:
        open_socket: Opens the bound, non-blocking socket (called once the
            other arguments are checked); the source owns and closes it.
        body_ids: Body id of each of ``TRACKED_PARTS``.
        rate_hz: Tick rate of ``frames()``, in Hz.
        repair: Repair thresholds.
        room_from_tracker: ``(3, 3)`` rotation from the tracker's room to the Z-up room.
        body_from_part: ``(3, 3)`` rotation from a part frame to its body's
            frame: a part's orientation is ``room_from_tracker @ rotation @
            body_from_part``.
        wait_timeout_s: Longest wait for the first usable datagram before
            ``frames()`` raises ``TimeoutError`` (``None``: wait until closed).
    """

    SCHEME: ClassVar[str] = ""
    """The spec's scheme, as in ``name``."""
    DEFAULT_PORT: ClassVar[int | None] = None
    """The port of a spec that gives none (``None``: a spec must give it)."""
    OPTION_KEYS: ClassVar[tuple[str, ...]] = ()
    """The tracker's own options of the spec, passed to the constructor by name."""
    DATAGRAM: ClassVar[str] = "datagram"
    """What one datagram is called in messages."""
    BODY: ClassVar[str] = "body"
    """What a body id is the id of, in messages."""

    def __init__(
        self,
        open_socket: Callable[[], socket.socket],
        *,
        body_ids: Mapping[str, int],
        rate_hz: float = 100.0,
        repair: RepairConfig | None = None,
        room_from_tracker: np.ndarray | None = None,
        body_from_part: np.ndarray | None = None,
        wait_timeout_s: float | None = None,
    ) -> None:
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz: expected a finite value > 0, got {rate_hz!r}")
        if wait_timeout_s is not None and not 0.0 <= wait_timeout_s < np.inf:
            raise ValueError(
                f"wait: expected a finite number of seconds >= 0, got {wait_timeout_s!r}"
            )
        self._ids = dict(body_ids)
        self._rate_hz = float(rate_hz)
        self._repair = repair or RepairConfig()
        self._room_from_tracker = np.eye(3) if room_from_tracker is None else room_from_tracker
        self._body_from_part = np.eye(3) if body_from_part is None else body_from_part
        self._wait_timeout_s = wait_timeout_s
        self._socket = open_socket()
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
    ) -> Self:
        """Open ``SCHEME://HOST:PORT?key=value&...`` (``parse_live_spec``).

        The query's body ids, with ``body_map`` over them; ``up``, ``wait`` and the
        ``OPTION_KEYS`` (after ``_spec_options``) go to the subclass's
        constructor, which takes ``(host, port, *, body_map, rate_hz, repair,
        wait_timeout_s, up, ...)``.

        Raises:
            ValueError: On a malformed address or option.
        """
        parsed = parse_live_spec(
            spec, cls.SCHEME, default_port=cls.DEFAULT_PORT, option_keys=cls.OPTION_KEYS
        )
        options = cls._spec_options(parsed.options)
        if parsed.up is not None:
            options["up"] = parsed.up
        open_source: Callable[..., Self] = cls
        return open_source(
            parsed.host,
            parsed.port,
            body_map={**parsed.body_map, **(body_map or {})},
            rate_hz=rate_hz,
            repair=repair,
            wait_timeout_s=parsed.wait_timeout_s,
            **options,
        )

    @classmethod
    def _spec_options(cls, options: dict[str, str]) -> dict[str, object]:
        """Constructor arguments from the spec's ``OPTION_KEYS`` (as given, by default)."""
        return dict(options)

    @abstractmethod
    def _decode(self, data: bytes) -> TrackerSample | None:
        """One datagram's sample, or ``None`` for a datagram that carries none.

        Raises:
            ValueError: On a malformed datagram (counted and skipped).
        """

    @property
    def name(self) -> str:
        """``SCHEME://HOST:PORT`` of the socket."""
        host, port = self.address
        return f"{self.SCHEME}://{host}:{port}"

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
            sample = self._decode(data)
        except ValueError:
            self._counts["malformed"] += 1
            return
        if sample is None:
            return
        positions = np.full((len(TRACKED_PARTS), 3), np.nan)
        orientations = np.full((len(TRACKED_PARTS), 4), np.nan)
        for p, part in enumerate(TRACKED_PARTS):
            pose = sample.poses.get(self._ids[part])
            if pose is None:
                continue
            positions[p] = self._room_from_tracker @ pose.position_m
            orientations[p] = quaternion_from_matrix(
                self._room_from_tracker @ pose.rotation @ self._body_from_part
            )
        raw_time = sample.timestamp_s if np.isfinite(sample.timestamp_s) else arrival
        if self._latest is None and not np.isfinite(positions[PELVIS]).all():
            return  # wait for a first sample with the waist
        sample_time = raw_time + self._time_offset
        last_time = self._repairer.last_time
        if np.isfinite(last_time) and sample_time < last_time - CLOCK_RESET_S:
            # The tracker's clock restarted (or wrapped at midnight): continue the time line.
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
            raise RuntimeError(f"{type(self).__name__}._frame before the first sample")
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
        for bit, flag_name in FLAG_NAMES.items():
            if flags & bit:
                self._flag_totals[flag_name] += 1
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
                    f"{self.name}: no {self.DATAGRAM} with the waist ({self.BODY} "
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
