"""Live OptiTrack NatNet over UDP (footfall.client.sources.natnet), real sockets on 127.0.0.1."""

from __future__ import annotations

import socket
import struct
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from network_helpers import frames_until_lost, with_udp_sender

from footfall.client.body_options import default_offsets
from footfall.client.profile import RECORDED_JOINTS, VR_TRACKERS
from footfall.client.sources import load_recording, open_source
from footfall.client.sources.csv import write_tracking_csv
from footfall.client.sources.natnet import NatNetSource, is_multicast, send_recording
from footfall.client.sources.natnet_packets import (
    NatNetFrame,
    NatNetRigidBody,
    encode_frame,
    parse_packet,
)
from footfall.client.sources.repair import RepairConfig
from footfall.client.sources.rotations import matrix_from_quaternion
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, FrameFlag, TrackingFrame

IDS = {"waist": 11, "head": 12, "left_hand": 13, "right_hand": 14}
QUERY = "waist=11&head=12&left_hand=13&right_hand=14"
EYE = np.eye(3)
# A quarter turn about Motive's vertical (+y): a yaw of 90° in the Z-up room.
QUARTER_TURN_ABOUT_Y = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def _packet(frame_number: int, timestamp_s: float, pelvis_x: float = 0.0, *untracked: str) -> bytes:
    """A Motive frame, Y up: the waist 1 m above the floor at ``x``, head and hands around it."""
    places = {
        "waist": (np.array([pelvis_x, 1.0, 0.0]), QUARTER_TURN_ABOUT_Y),
        "head": (np.array([pelvis_x, 1.7, 0.0]), EYE),
        "left_hand": (np.array([pelvis_x, 1.0, -0.3]), EYE),  # room +y is Motive -z
        "right_hand": (np.array([pelvis_x, 1.0, 0.3]), EYE),
    }
    bodies = {
        IDS[part]: NatNetRigidBody(part not in untracked, position, rotation)
        for part, (position, rotation) in places.items()
    }
    return encode_frame(NatNetFrame(frame_number, timestamp_s, bodies))


def _source(**overrides: object) -> NatNetSource:
    options: dict[str, object] = {
        "rate_hz": 100.0,
        "repair": RepairConfig(stall_gap_s=0.1, hold_max_s=0.3, extrapolate_max_s=0.05),
        "wait_timeout_s": 5.0,
    }
    options.update(overrides)
    return NatNetSource("127.0.0.1", 0, body_map=IDS, **options)  # type: ignore[arg-type]


@pytest.fixture()
def live() -> Iterator[tuple[NatNetSource, socket.socket]]:
    with with_udp_sender(_source()) as pair:
        yield pair


def _started(live: tuple[NatNetSource, socket.socket], packet: bytes) -> Iterator[TrackingFrame]:
    """Send ``packet``, start the source's frames and take the first."""
    source, sender = live
    sender.sendto(packet, source.address)
    frames = source.frames()
    next(frames)
    return frames


def test_motive_y_up_becomes_z_up_and_an_untracked_body_is_repaired(
    live: tuple[NatNetSource, socket.socket],
) -> None:
    source, sender = live
    sender.sendto(_packet(1, 10.00, 0.0, "waist"), source.address)  # no waist: not a start
    sender.sendto(_packet(2, 10.01, 0.0), source.address)
    frames = source.frames()
    first = next(frames)
    assert first.time_s == 0.0
    np.testing.assert_allclose(first.positions[PELVIS], [0.0, 0.0, 1.0], atol=1e-6)
    np.testing.assert_allclose(first.positions[HEAD], [0.0, 0.0, 1.7], atol=1e-6)
    np.testing.assert_allclose(first.positions[LEFT_HAND], [0.0, 0.3, 1.0], atol=1e-6)
    # The quarter turn about Motive's y is a yaw of 90° about the room's z.
    np.testing.assert_allclose(
        first.orientations[PELVIS], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)], atol=1e-6
    )
    np.testing.assert_allclose(first.orientations[HEAD], [1.0, 0, 0, 0], atol=1e-6)
    assert first.flags & ~FrameFlag.STALLED == 0

    sender.sendto(_packet(3, 10.02, 0.01, "left_hand"), source.address)
    untracked = next(frames)
    assert untracked.flags & FrameFlag.MISSING
    np.testing.assert_allclose(untracked.positions[LEFT_HAND, 1:], [0.3, 1.0], atol=1e-6)
    assert 0.01 - 1e-6 <= untracked.positions[PELVIS, 0] <= 0.01 + 0.05 * 1.0 + 1e-6
    assert source.stats["missing"] >= 1 and source.stats["datagrams"] == 3


def test_each_tick_drains_every_waiting_frame_and_yields_the_newest(
    live: tuple[NatNetSource, socket.socket],
) -> None:
    source, sender = live
    frames = _started(live, _packet(1, 0.00, 0.0))
    for k in range(1, 6):  # five frames while the consumer is busy, 1 m/s along x
        sender.sendto(_packet(1 + k, k / 100.0, k / 100.0), source.address)
    newest = next(frames)
    assert 0.05 - 1e-6 <= newest.positions[PELVIS, 0] <= 0.05 + 0.05 * 1.0 + 1e-6
    stats = source.stats
    assert stats["datagrams"] == 6 and stats["frames"] == 2 and stats["dropped_samples"] == 0


def test_a_paused_sender_is_stalled_then_lost_then_live_again(
    live: tuple[NatNetSource, socket.socket],
) -> None:
    source, sender = live
    sender.sendto(_packet(1, 0.0, 0.2), source.address)
    seen = frames_until_lost(source)
    for frame in seen:
        np.testing.assert_allclose(frame.positions[PELVIS], [0.2, 0.0, 1.0], atol=1e-6)
    sender.sendto(_packet(2, 0.5, 0.3), source.address)  # the sender resumes
    resumed = next(source.frames())
    assert not resumed.flags & (FrameFlag.STALLED | FrameFlag.LOST)
    np.testing.assert_allclose(resumed.positions[PELVIS], [0.3, 0.0, 1.0], atol=1e-6)
    assert source.stats["lost"] >= 1 and source.stats["stalled"] >= source.stats["lost"]


def test_a_motive_clock_restart_is_rebased_not_dropped(
    live: tuple[NatNetSource, socket.socket],
) -> None:
    source, sender = live
    frames = _started(live, _packet(90_000, 5000.0, 0.0))
    sender.sendto(_packet(1, 0.004, 0.01), source.address)  # Motive restarted: timestamp ~0
    restarted = next(frames)
    assert restarted.flags & FrameFlag.TIME
    assert restarted.positions[PELVIS, 0] >= 0.01 - 1e-6  # accepted, not held
    sender.sendto(_packet(2, 0.012, 0.02), source.address)
    after = next(frames)
    assert after.positions[PELVIS, 0] >= 0.02 - 1e-6
    assert source.stats["clock_resets"] == 1 and source.stats["dropped_samples"] == 0


def test_malformed_packets_are_counted_and_skipped(
    live: tuple[NatNetSource, socket.socket],
) -> None:
    source, sender = live
    good = _packet(1, 1.0, 0.4)
    server_info = struct.pack("<HH", 1, 264) + b"Motive".ljust(256, b"\0") + bytes(8)
    for data in (b"\x07\x00", good[:50], server_info, good):
        sender.sendto(data, source.address)
    frame = next(source.frames())
    np.testing.assert_allclose(frame.positions[PELVIS], [0.4, 0.0, 1.0], atol=1e-6)
    stats = source.stats
    assert stats["datagrams"] == 4 and stats["malformed"] == 2  # server info: skipped, not bad


def test_no_frame_with_the_waist_times_out_and_close_ends_frames() -> None:
    quick = _source(wait_timeout_s=0.2)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sender.sendto(_packet(1, 0.0, 0.0, "waist"), quick.address)
        with pytest.raises(TimeoutError, match=r"no NatNet frame with the waist \(rigid body 11\)"):
            next(quick.frames())
        assert quick.stats["datagrams"] == 1
    finally:
        sender.close()
        quick.close()
    assert list(quick.frames()) == []


def test_a_recorded_clip_sent_as_natnet_gives_the_file_source_samples(tmp_path: Path) -> None:
    """The clip through NatNet packets on loopback equals the file source within 1 mm."""
    squat = load_recording("synthetic:squat?duration=1.5", rate_hz=60.0)
    write_tracking_csv(tmp_path / "squat.csv", squat.times, squat.positions, squat.orientations)
    clip = load_recording(str(tmp_path / "squat.csv"), rate_hz=60.0)  # the file source
    # No extrapolation: every live frame is one received sample, as it came.
    source = _source(repair=RepairConfig(extrapolate_max_s=0.0), rate_hz=100.0)
    stop = threading.Event()
    thread = threading.Thread(
        target=send_recording,
        args=(clip, source.address),
        kwargs={"body_map": IDS, "stop": stop},
    )
    thread.start()
    frames = []
    try:
        for frame in source.frames():
            frames.append(frame)
            if len(frames) >= 300 or source.stats["datagrams"] == len(clip.times):
                break  # the frame of this tick holds the last sample
    finally:
        stop.set()
        thread.join(timeout=5.0)
        source.close()
    assert not thread.is_alive()
    assert source.stats["datagrams"] == len(clip.times) and source.stats["malformed"] == 0
    assert np.ptp(clip.positions[:, PELVIS, 2]) > 0.2  # the clip moves
    matched = []
    for frame in frames:
        distances = np.linalg.norm(clip.positions - frame.positions, axis=2).max(axis=1)
        sample = int(np.argmin(distances))
        np.testing.assert_allclose(frame.positions, clip.positions[sample], atol=1e-3)
        dots = np.abs(np.sum(frame.orientations * clip.orientations[sample], axis=1))
        np.testing.assert_allclose(dots, 1.0, atol=1e-6)
        matched.append(sample)
    assert matched[-1] == len(clip.times) - 1
    assert len(set(matched)) > len(clip.times) // 2  # most samples were seen


def test_open_source_spec_z_up_and_name() -> None:
    source = open_source(f"natnet://127.0.0.1:0?{QUERY}&up=z&version=4.0&wait=2")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert isinstance(source, NatNetSource)
        assert source.name.startswith("natnet://127.0.0.1:") and source.recording() is None
        body = NatNetRigidBody(True, np.array([1.0, 2.0, 0.9]), EYE)
        packet = encode_frame(NatNetFrame(1, 0.0, {11: body}), (4, 0))
        sender.sendto(packet, source.address)
        frame = next(source.frames())
        np.testing.assert_allclose(frame.positions[PELVIS], [1.0, 2.0, 0.9], atol=1e-6)
        assert np.isnan(frame.positions[HEAD]).all()  # rigid body 12 never seen
        assert frame.flags & FrameFlag.MISSING
    finally:
        sender.close()
        source.close()


ALL_BUT_RIGHT_HAND = "waist=11&head=12&left_hand=13"
LOCAL = "natnet://127.0.0.1:0"


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            f"natnet://127.0.0.1?{ALL_BUT_RIGHT_HAND}",
            "body_map: expected a Motive rigid-body id for each of head, left_hand, right_hand "
            "and waist, missing right_hand",
        ),
        ("natnet://127.0.0.1", "missing head, left_hand, right_hand, waist"),
        (
            f"natnet://127.0.0.1:99999?{QUERY}",
            "spec: expected natnet://HOST[:PORT], PORT in 0-65535",
        ),
        (f"natnet://127.0.0.1:port?{QUERY}", "PORT in 0-65535, got 'natnet://127.0.0.1:port?"),
        (f"natnet://?{QUERY}", "spec: expected natnet://HOST[:PORT], got 'natnet://?waist=11"),
        (f"{LOCAL}?{ALL_BUT_RIGHT_HAND}&right_hand=-4", "expected a body id >= 0, got '-4'"),
        (f"{LOCAL}?{QUERY}&nose=5", "body_map: expected parts among head"),
        (f"{LOCAL}?{QUERY}&up=x", "up: expected 'y' or 'z', got 'x'"),
        (f"{LOCAL}?{QUERY}&version=2.9", "version: expected a NatNet version among"),
        (f"{LOCAL}?{QUERY}&wait=soon", "wait: expected a number of seconds, got 'soon'"),
        (
            f"natnet://239.255.42.99:0?{QUERY}&interface=eth0",
            "interface: expected an IPv4 address, got 'eth0'",
        ),
        (f"natnet://256.1.1.1:1511?{QUERY}", "natnet://256.1.1.1:1511: cannot listen there"),
    ],
)
def test_bad_specs(spec: str, message: str) -> None:
    with pytest.raises(ValueError) as error:
        open_source(spec)
    assert message in str(error.value)


def test_multicast_groups_are_recognised() -> None:
    assert is_multicast("239.255.42.99") and is_multicast("224.0.0.1")
    assert not is_multicast("127.0.0.1") and not is_multicast("0.0.0.0")
    assert not is_multicast("localhost")


def test_send_recording_clears_the_valid_bit_of_untracked_parts() -> None:
    recording = load_recording("synthetic:standing?duration=0.1", rate_hz=50.0)
    recording.positions[:, [HEAD, LEFT_HAND]] = np.nan
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    receiver.bind(("127.0.0.1", 0))
    receiver.settimeout(5.0)
    try:
        sent = send_recording(
            recording, receiver.getsockname(), body_map=IDS, up="z", realtime=False
        )
        packets = [receiver.recv(65536) for _ in range(sent)]
    finally:
        receiver.close()
    assert sent == len(recording.times) == len(packets)
    last = parse_packet(packets[-1])
    assert last is not None and last.frame_number == sent - 1
    valid = {body_id: body.tracking_valid for body_id, body in last.rigid_bodies.items()}
    assert valid == {11: True, 12: False, 13: False, 14: True}
    pelvis = last.rigid_bodies[11]
    np.testing.assert_allclose(pelvis.position_m, recording.positions[-1, PELVIS], atol=1e-6)
    expected = matrix_from_quaternion(recording.orientations[-1, PELVIS])
    np.testing.assert_allclose(pelvis.rotation, expected, atol=1e-6)


def test_natnet_trackers_are_worn_vr_kit() -> None:
    assert default_offsets(f"natnet://239.255.42.99?{QUERY}") == VR_TRACKERS
    assert default_offsets("figure8") == RECORDED_JOINTS
