"""Live tracking: OptiTrack Motive's NatNet stream over UDP (issue 25).

``open_source("natnet://HOST[:PORT]?waist=1&head=2&left_hand=3&right_hand=4")``
listens for NatNet frames on that UDP address, port 1511 (NatNet's data
port) by default. A multicast HOST (Motive's default is ``239.255.42.99``)
is joined on the interface of the ``interface=`` option (default
``0.0.0.0``: the one the system picks); any other HOST is bound as it is
(``0.0.0.0`` for every interface, port ``0`` for an ephemeral one, see
``NatNetSource.address``), which receives what is sent there, such as
``send_recording``'s frames. The source only listens: it sends no connect request
to Motive's command port (1510), so Motive's unicast mode, which streams to
connected clients only, is not covered.

One packet is one frame (``footfall.client.sources.natnet_packets``, decoded
by the ``natnet`` client library): the rigid bodies by Motive's streaming id,
each with its position in m, orientation quaternion and tracking-valid bit,
and Motive's timestamp in s. A body whose tracking-valid bit is clear counts
as not tracked (as a DTrack quality < 0); packets of other messages are
skipped; a malformed packet is counted and skipped. The NatNet version is
not in the packets: ``version=`` gives the one Motive streams (default 4.1,
Motive 3.1's; 4.0 for Motive 3.0, 3.1 or 3.0 for Motive 2.x).

Configuration: ``body_map`` (or the spec's query) maps every part to a rigid
body's streaming id, as Motive shows it; there is no default. Motive's room
is Y up by default: ``up=y`` (default) maps it to the Z-up room,
``(x, y, z) -> (x, -z, y)``, and a rigid body's own axes with it, since
Motive gives a new rigid body the room's axes: a body created upright and
facing Motive's +x has the identity part frame (x forward, y left, z up).
``up=z`` keeps the axes, for Motive streaming Z up.

Timing, repair, stalls and clock restarts are those of every live source
(``footfall.client.sources.live``), Motive's timestamp ordering the samples.
"""

from __future__ import annotations

import ipaddress
import socket
import threading
from collections.abc import Mapping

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
from footfall.client.sources.natnet_packets import (
    DEFAULT_VERSION,
    NatNetFrame,
    NatNetRigidBody,
    check_version,
    encode_frame,
    parse_packet,
    parse_version,
)
from footfall.client.sources.repair import RepairConfig
from footfall.client.tracking import TrackingRecording

DATA_PORT = 1511
"""NatNet's default data port."""

ID_NAME = "Motive rigid-body id"


def is_multicast(host: str) -> bool:
    """Whether ``host`` is an IPv4 multicast group address (224.0.0.0/4)."""
    try:
        return ipaddress.ip_address(host).is_multicast
    except ValueError:
        return False


def membership_request(group: str, interface: str) -> bytes:
    """The ``IP_ADD_MEMBERSHIP`` argument: join ``group`` on the interface of that address.

    Raises:
        ValueError: When ``interface`` is no IPv4 address.
    """
    try:
        return socket.inet_aton(group) + socket.inet_aton(interface)
    except OSError:
        raise ValueError(f"interface: expected an IPv4 address, got {interface!r}") from None


def _open(host: str, port: int, interface: str) -> socket.socket:
    if not is_multicast(host):
        return bind_udp(NatNetSource.SCHEME, host, port)
    request = membership_request(host, interface)
    sock = bind_udp(NatNetSource.SCHEME, "0.0.0.0", port)
    try:
        sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, request)
    except OSError as error:
        sock.close()
        raise ValueError(
            f"natnet://{host}:{port}: cannot join the multicast group on interface "
            f"{interface} ({error})"
        ) from None
    return sock


class NatNetSource(LiveSource):
    """A ``FrameSource`` reading Motive's NatNet frames from a UDP socket.

    ``NatNetSource.from_spec("natnet://HOST[:PORT]?waist=ID&head=ID&left_hand=ID&right_hand=ID")``
    opens one from a spec, with the options ``up=y|z``, ``version=4.1``,
    ``interface=IP`` and ``wait=S``.

    Args:
        host: Address to listen on, or a multicast group to join.
        port: UDP port (0: ephemeral).
        body_map: Part (or ``waist``) to Motive rigid-body streaming id, every part.
        rate_hz: Tick rate of ``frames()``, in Hz.
        repair: Repair thresholds.
        up: ``"y"`` (Motive's default room, Y up) or ``"z"``.
        version: NatNet version of the stream (major, minor).
        interface: IPv4 address of the interface a multicast group is joined on.
        wait_timeout_s: Longest wait for the first usable frame before
            ``frames()`` raises ``TimeoutError`` (``None``: wait until closed).
    """

    SCHEME = "natnet"
    DEFAULT_PORT = DATA_PORT
    OPTION_KEYS = ("version", "interface")
    DATAGRAM = "NatNet frame"
    BODY = "rigid body"

    def __init__(
        self,
        host: str = "0.0.0.0",
        port: int = DATA_PORT,
        *,
        body_map: Mapping[str, object],
        rate_hz: float = 100.0,
        repair: RepairConfig | None = None,
        up: str = "y",
        version: tuple[int, int] = DEFAULT_VERSION,
        interface: str = "0.0.0.0",
        wait_timeout_s: float | None = None,
    ) -> None:
        room_from_tracker = axis_change(up)
        check_version(version)
        self._version = version
        self._group = host if is_multicast(host) else None
        super().__init__(
            lambda: _open(host, port, interface),
            body_ids=body_ids(body_map, id_name=ID_NAME),
            rate_hz=rate_hz,
            repair=repair,
            room_from_tracker=room_from_tracker,
            body_from_part=room_from_tracker.T,
            wait_timeout_s=wait_timeout_s,
        )

    @classmethod
    def _spec_options(cls, options: dict[str, str]) -> dict[str, object]:
        arguments: dict[str, object] = dict(options)
        if "version" in options:
            arguments["version"] = parse_version(options["version"])
        return arguments

    @property
    def name(self) -> str:
        """``natnet://HOST:PORT``: the multicast group, else the bound address."""
        host, port = self.address
        return f"{self.SCHEME}://{self._group or host}:{port}"

    def _decode(self, data: bytes) -> TrackerSample | None:
        frame = parse_packet(data, self._version)
        if frame is None:
            return None
        return TrackerSample.of_bodies(frame.timestamp_s, frame.rigid_bodies)


def send_recording(
    recording: TrackingRecording,
    address: tuple[str, int],
    *,
    body_map: Mapping[str, object],
    up: str = "y",
    version: tuple[int, int] = DEFAULT_VERSION,
    realtime: bool = True,
    stop: threading.Event | None = None,
) -> int:
    """Replay a recording as Motive's NatNet frames to ``address`` (a Motive simulator).

    Each sample becomes one ``NAT_FRAMEOFDATA`` packet (frame number = sample
    index, timestamp = sample time); a part that is NaN is sent with its
    tracking-valid bit clear; a missing quaternion is sent as the identity.
    ``up`` is the room the packets are in, as the listening source's.

    Args:
        recording: What to send (room Z up).
        address: UDP (host, port) of the listening client.
        body_map: Part (or ``waist``) to rigid-body streaming id, every part.
        up: ``"y"`` (Motive's default) or ``"z"``.
        version: NatNet version of the packets.
        realtime: Pace the packets to the recording's times.
        stop: Set it to end the replay early.

    Returns:
        The number of packets sent.
    """
    ids = body_ids(body_map, id_name=ID_NAME)
    tracker_from_room = axis_change(up).T
    check_version(version)

    def encode(index: int, time_s: float, poses: dict[str, BodyPose | None]) -> bytes:
        bodies = {
            ids[part]: NatNetRigidBody(False, np.zeros(3), np.eye(3))
            if pose is None
            else NatNetRigidBody(
                True,
                tracker_from_room @ pose.position_m,
                tracker_from_room @ pose.rotation @ tracker_from_room.T,
            )
            for part, pose in poses.items()
        }
        return encode_frame(NatNetFrame(index, time_s, bodies), version)

    return replay(recording, address, encode, realtime=realtime, stop=stop)
