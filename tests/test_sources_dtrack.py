"""Live DTrack2 ASCII over UDP (footfall.client.sources.dtrack), with real sockets on 127.0.0.1."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from network_helpers import frames_until_lost, with_udp_sender

from footfall.client.sources import load_recording, open_source
from footfall.client.sources.dtrack import (
    DTrackSource,
    format_datagram,
    parse_datagram,
    send_recording,
)
from footfall.client.sources.repair import RepairConfig
from footfall.client.tracking import HEAD, LEFT_HAND, PELVIS, FrameFlag

EYE = np.eye(3)
TURN = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about z


def _bodies(
    pelvis_x: float = 0.0, **quality: float
) -> dict[int, tuple[float, np.ndarray, np.ndarray]]:
    return {
        0: (quality.get("waist", 1.0), np.array([pelvis_x, 0.0, 1.0]), TURN),
        1: (quality.get("head", 1.0), np.array([pelvis_x, 0.0, 1.7]), EYE),
        2: (quality.get("left_hand", 1.0), np.array([pelvis_x, 0.3, 1.0]), EYE),
        3: (quality.get("right_hand", 1.0), np.array([pelvis_x, -0.3, 1.0]), EYE),
    }


@pytest.fixture()
def live() -> Iterator[tuple[DTrackSource, socket.socket]]:
    source = DTrackSource(
        "127.0.0.1",
        0,
        rate_hz=100.0,
        repair=RepairConfig(stall_gap_s=0.1, hold_max_s=0.3, extrapolate_max_s=0.05),
        wait_timeout_s=5.0,
    )
    with with_udp_sender(source) as pair:
        yield pair


def test_parse_reads_6d_skips_other_lines_and_is_column_wise() -> None:
    text = (
        "fr 21753\r\nts 39596.024831\r\n6dcal 2\r\n3d 1 [5 1.0][1 2 3]\r\n"
        "6d 2 [0 1.000][326.848 -187.216 109.607 -160.47 -3.69 -7.09]"
        "[0 1 0 -1 0 0 0 0 1] [4 -1.000][0 0 0 0 0 0][1 0 0 0 1 0 0 0 1]\r\n"
        "gl 0\r\n"
    )
    frame = parse_datagram(text.encode())
    assert frame.frame_number == 21753 and frame.timestamp_s == pytest.approx(39596.024831)
    assert set(frame.bodies) == {0, 4}
    np.testing.assert_allclose(frame.bodies[0].position_m, [0.326848, -0.187216, 0.109607])
    # b0 b1 b2 = (0, 1, 0) is the first column: the body's x axis points along room +y.
    np.testing.assert_array_equal(frame.bodies[0].rotation @ [1, 0, 0], [0, 1, 0])
    assert frame.bodies[4].quality < 0


def test_format_parse_round_trip() -> None:
    data = format_datagram(7, 1.25, _bodies(0.5))
    frame = parse_datagram(data)
    assert frame.frame_number == 7 and frame.timestamp_s == 1.25
    np.testing.assert_allclose(frame.bodies[2].position_m, [0.5, 0.3, 1.0])
    np.testing.assert_allclose(frame.bodies[0].rotation, TURN)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("fr abc", "malformed DTrack line 'fr abc'"),
        ("6d 2 [0 1.0][1 2 3 4 5 6][1 0 0 0 1 0 0 0 1]", "expected 6 [..] blocks for 2 bodies"),
        ("6d 1 [0 1.0][1 2 3][1 0 0 0 1 0 0 0 1]", "expected [id quality][6 numbers][9 numbers]"),
    ],
)
def test_parse_malformed(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("(", r"\(")):
        parse_datagram(text)


def test_live_frames_repair_untracked_jump_and_time(
    live: tuple[DTrackSource, socket.socket],
) -> None:
    source, sender = live
    address = source.address
    sender.sendto(format_datagram(1, 10.00, _bodies(0.0)), address)
    frames = source.frames()
    first = next(frames)
    assert first.time_s == 0.0
    np.testing.assert_allclose(first.positions[PELVIS], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(first.positions[HEAD], [0.0, 0.0, 1.7])
    # Room Z up: the waist's rotation (90° about z) is its orientation.
    np.testing.assert_allclose(first.orientations[PELVIS], [np.sqrt(0.5), 0, 0, np.sqrt(0.5)])
    assert first.flags & ~FrameFlag.STALLED == 0

    sender.sendto(format_datagram(2, 10.01, _bodies(0.01, left_hand=-1.0)), address)
    untracked = next(frames)
    assert untracked.flags & FrameFlag.MISSING
    assert 0.01 - 1e-9 <= untracked.positions[PELVIS, 0] <= 0.01 + 0.05 * 1.0 + 1e-9
    np.testing.assert_allclose(untracked.positions[LEFT_HAND, 1:], [0.3, 1.0])

    sender.sendto(format_datagram(3, 10.02, _bodies(5.0)), address)  # 5 m in 10 ms
    jumped = next(frames)
    assert jumped.flags & FrameFlag.JUMP
    assert jumped.positions[PELVIS, 0] < 0.1

    sender.sendto(format_datagram(4, 10.02, _bodies(0.03)), address)  # repeated ts
    sender.sendto(format_datagram(2, 10.005, _bodies(0.03)), address)  # out of order
    sender.sendto(b"6d 1 [0 1.0][garbage]", address)
    repeated = next(frames)
    assert repeated.flags & FrameFlag.TIME
    stats = source.stats
    assert stats["datagrams"] == 6 and stats["malformed"] == 1 and stats["dropped_samples"] == 2
    assert stats["frames"] == 4 and stats["missing"] >= 1 and stats["jump"] >= 1
    assert stats["time"] >= 1


def test_stalled_stream_is_held_then_lost(live: tuple[DTrackSource, socket.socket]) -> None:
    source, sender = live
    sender.sendto(format_datagram(1, 0.0, _bodies(0.2)), source.address)
    seen = frames_until_lost(source)
    for frame in seen:
        np.testing.assert_allclose(frame.positions[PELVIS], [0.2, 0.0, 1.0])
    assert source.stats["lost"] >= 1 and source.stats["stalled"] > source.stats["lost"] - 1
    times = [frame.time_s for frame in seen]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))


def test_a_real_sender_at_60_hz_drives_the_waist(live: tuple[DTrackSource, socket.socket]) -> None:
    source, sender = live
    address = source.address
    stop = threading.Event()

    def send() -> None:
        for k in range(60):  # 1 s at 60 Hz, walking +x at 1 m/s
            if stop.is_set():
                return
            sender.sendto(format_datagram(k, k / 60.0, _bodies(k / 60.0)), address)
            stop.wait(1 / 60.0)

    thread = threading.Thread(target=send, daemon=True)
    thread.start()
    try:
        xs = []
        for frame in source.frames():
            xs.append(frame.positions[PELVIS, 0])
            if len(xs) >= 150:
                break
    finally:
        stop.set()
        thread.join(timeout=5.0)
    assert not thread.is_alive()
    assert max(xs) == pytest.approx(59 / 60.0, abs=0.06)
    # Held or extrapolated (at most 50 ms at 1 m/s) between datagrams: never a jump.
    assert np.abs(np.diff(xs)).max() < 0.06
    assert source.stats["datagrams"] == 60


def test_wait_timeout_and_close(live: tuple[DTrackSource, socket.socket]) -> None:
    source, _ = live
    quick = DTrackSource("127.0.0.1", 0, wait_timeout_s=0.1)
    try:
        with pytest.raises(TimeoutError, match=r"no DTrack datagram with the waist \(body 0\)"):
            next(quick.frames())
    finally:
        quick.close()
    source.close()
    assert list(source.frames()) == []


def test_open_source_spec_and_body_map() -> None:
    source = open_source("dtrack://127.0.0.1:0?head=5&waist=4&up=y&wait=2")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert isinstance(source, DTrackSource)
        assert source.name.startswith("dtrack://127.0.0.1:") and source.recording() is None
        bodies = {
            4: (1.0, np.array([1.0, 0.9, -2.0]), EYE),
            5: (1.0, np.array([1.0, 1.6, -2.0]), EYE),
        }
        sender.sendto(format_datagram(1, 0.0, bodies), source.address)
        frame = next(source.frames())
        # Y-up room: (x, y, z) -> (x, -z, y).
        np.testing.assert_allclose(frame.positions[PELVIS], [1.0, 2.0, 0.9])
        np.testing.assert_allclose(frame.positions[HEAD], [1.0, 2.0, 1.6])
        assert np.isnan(frame.positions[LEFT_HAND]).all()  # body 2 never seen
        assert frame.flags & FrameFlag.MISSING
    finally:
        sender.close()
        source.close()


WAIT_EXPECTED = "wait: expected a finite number of seconds >= 0"


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("dtrack://127.0.0.1", "spec: expected dtrack://HOST:PORT, got 'dtrack://127.0.0.1'"),
        ("dtrack://127.0.0.1:0?head=x", "body_map['head']: expected a body id >= 0, got 'x'"),
        ("dtrack://127.0.0.1:0?nose=1", "body_map: expected parts among head"),
        ("dtrack://127.0.0.1:0?up=x", "up: expected 'y' or 'z', got 'x'"),
        ("dtrack://256.1.1.1:5000", "dtrack://256.1.1.1:5000: cannot listen there"),
        ("dtrack://127.0.0.1:0?wait=nan", f"{WAIT_EXPECTED}, got nan"),
        ("dtrack://127.0.0.1:0?wait=-1", f"{WAIT_EXPECTED}, got -1.0"),
        ("dtrack://127.0.0.1:0?wait=soon", "wait: expected a number of seconds, got 'soon'"),
    ],
)
def test_bad_specs(spec: str, message: str) -> None:
    with pytest.raises(ValueError) as error:
        open_source(spec)
    assert message in str(error.value)


def test_send_recording_replays_a_synthetic_motion_into_a_live_source(
    live: tuple[DTrackSource, socket.socket],
) -> None:
    source, _ = live
    recording = load_recording("synthetic:figure8?duration=0.5", rate_hz=60.0)
    stop = threading.Event()
    thread = threading.Thread(
        target=send_recording, args=(recording, source.address), kwargs={"stop": stop}
    )
    thread.start()
    try:
        frames = []
        for frame in source.frames():
            frames.append(frame)
            if len(frames) >= 80:
                break
    finally:
        stop.set()
        thread.join(timeout=5.0)
    assert not thread.is_alive()
    assert source.stats["datagrams"] == len(recording.times)
    last = frames[-1]
    np.testing.assert_allclose(last.positions[PELVIS], recording.positions[-1, PELVIS], atol=1e-3)
    np.testing.assert_allclose(
        np.abs(last.orientations[PELVIS] @ recording.orientations[-1, PELVIS]), 1.0, atol=1e-5
    )


def test_tracker_clock_restart_is_rebased_not_dropped(
    live: tuple[DTrackSource, socket.socket],
) -> None:
    source, sender = live
    sender.sendto(format_datagram(1000, 86399.99, _bodies(0.0)), source.address)
    frames = source.frames()
    next(frames)
    sender.sendto(format_datagram(1001, 0.005, _bodies(0.01)), source.address)  # midnight wrap
    wrapped = next(frames)
    assert wrapped.flags & FrameFlag.TIME
    assert wrapped.positions[PELVIS, 0] >= 0.01 - 1e-9  # accepted, not held
    sender.sendto(format_datagram(1002, 0.015, _bodies(0.02)), source.address)
    after = next(frames)
    assert after.positions[PELVIS, 0] >= 0.02 - 1e-9
    assert source.stats["clock_resets"] == 1 and source.stats["dropped_samples"] == 0
