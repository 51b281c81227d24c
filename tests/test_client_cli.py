"""``footfall client`` as a subprocess: no server, late server, clean stops, bad input."""

import re
import signal

import pytest
from network_helpers import free_base_port, wait_for

from footfall.server import transport
from footfall.server.probe_cli import query

SOURCE = "synthetic:figure8?duration=600"


def test_client_runs_without_a_server_joins_when_it_starts_and_stops_on_sigterm(processes):
    base = free_base_port()
    address = transport.ServerAddress("127.0.0.1", base)
    client = processes.start(
        "client",
        "--server",
        f"127.0.0.1:{base}",
        "--user",
        "early",
        "--source",
        SOURCE,
        name="client",
    )
    wait_for(lambda: "publishing to" in processes.log(client), 60, "the client to start")
    assert client.poll() is None  # no server: it keeps running
    processes.start("server", "--port", str(base), name="server")

    def joined():
        reply = query(address, 1.0)
        return reply and [(a.user, a.has_skeleton) for a in reply.avatars] == [("early", True)]

    wait_for(joined, 60, "the client to reach the late server by itself")
    processes.kill(client, signal.SIGTERM)
    assert client.returncode == 0
    log = processes.log(client)
    assert "connected to the server" in log and "stopped after" in log
    assert "Traceback" not in log


def test_ctrl_c_stops_the_client_cleanly(processes):
    base = free_base_port()
    client = processes.start(
        "client", "--server", f"127.0.0.1:{base}", "--source", "standing", name="client"
    )
    wait_for(lambda: "publishing to" in processes.log(client), 60, "the client to start")
    processes.kill(client, signal.SIGINT)
    assert client.returncode == 0 and "stopped after" in processes.log(client)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (("--source", "no-such-motion"), "footfall client: spec: expected "),
        (("--source", "figure8", "--server", "host:x"), "expected an integer PORT"),
        (("--source", "figure8", "--rate", "0"), "--rate: expected 1..1000 Hz, got 0.0"),
        (("--source", "figure8", "--colour", "2,0,0"), "expected R,G,B with each in [0, 1]"),
        (("--source", "figure8", "--height", "short"), "expected a height in m within (0.5, 2.5)"),
        (("--source", "figure8", "--height", "auto", "--calibration-s", "0"),
         "--calibration-s: expected 0.3..60 s, got 0.0"),
        (("--source", "figure8", "--curve", "/nonexistent"), "curve: expected the key file"),
        (("--source", "natnet://127.0.0.1:0?waist=1"), "missing head, left_hand, right_hand"),
    ],
)
def test_bad_input_exits_2_with_a_message(capsys, arguments, message):
    from footfall.cli import main

    try:
        status = main(["client", *arguments])
    except SystemExit as error:  # argparse's own errors
        status = error.code
    assert status == 2
    assert message in capsys.readouterr().err


def _run_once(processes, source, *options, name):
    """A client over ``source`` with ``--once`` and no server; its log once it stopped (exit 0)."""
    client = processes.start(
        "client", "--server", f"127.0.0.1:{free_base_port()}", "--source", source, "--once",
        *options, name=name,
    )
    assert client.wait(timeout=60) == 0
    return processes.log(client)


def test_once_stops_at_the_end_of_a_short_source(processes):
    log = _run_once(processes, "synthetic:standing?duration=0.5", "--height", "1.75", name="short")
    ticks = re.search(r"stopped after (\d+) ticks", log)
    assert ticks is not None and 50 <= int(ticks.group(1)) <= 51  # 0.5 s at 100 Hz


def test_by_default_the_operator_is_measured_before_the_avatar_starts(processes):
    log = _run_once(
        processes, "synthetic:standing?duration=1.5&height=1.6",
        "--calibration-s", "0.5", name="measured",
    )
    assert "measuring the operator over 0.5 s" in log
    size = re.search(
        r"operator measured: height (\d\.\d+) m, torso (\d\.\d+) m, arm (\d\.\d+) m", log
    )
    assert size is not None and 1.55 < float(size.group(1)) < 1.65
    assert 0.45 < float(size.group(3)) < 0.75  # arms that reach the actor's hands
    assert "from 51 upright of 51 samples" in log
    # the measured half second settles the avatar unpublished; the rest is published
    ticks = re.search(r"stopped after (\d+) ticks", log)
    assert ticks is not None and int(ticks.group(1)) == 151 - 51
    assert log.index("operator measured") < log.index("publishing to")


def test_the_measurement_waits_for_an_upright_operator(processes, tmp_path):
    from footfall.client.sources import load_recording
    from footfall.client.sources.csv import write_tracking_csv

    recording = load_recording("synthetic:standing?duration=2&height=1.7")
    positions = recording.positions.copy()
    positions[:100, 0, 2] = positions[:100, 3, 2] - 0.1  # the first second bent over the kit
    write_tracking_csv(tmp_path / "late.csv", recording.times, positions)
    log = _run_once(
        processes, str(tmp_path / "late.csv"), "--height", "auto", "--calibration-s", "0.5",
        name="late",
    )
    assert "still measuring: body size: 0 upright samples" in log
    size = re.search(r"operator measured: height (\d\.\d+) m", log)
    upright = re.search(r"from (\d+) upright", log)
    assert size is not None and 1.65 < float(size.group(1)) < 1.75
    assert upright is not None and int(upright.group(1)) >= 30
    # a source that ends within the calibration: measured on what it gave
    log = _run_once(
        processes, str(tmp_path / "late.csv"), "--height", "auto", "--calibration-s", "5",
        name="short",
    )
    # (the upright second, less the ticks the source's repair held the head through its jump)
    upright = re.search(r"from (\d+) upright of 201 samples", log)
    assert upright is not None and 90 <= int(upright.group(1)) <= 101
    assert re.search(r"stopped after 0 ticks", log)
    # bent over for longer than 10 calibrations (3 s): refused, with the reason
    recording = load_recording("synthetic:standing?duration=4&height=1.7")
    positions = recording.positions.copy()
    positions[:, 0, 2] = positions[:, 3, 2] - 0.1
    write_tracking_csv(tmp_path / "bent.csv", recording.times, positions)
    client = processes.start(
        "client", "--server", f"127.0.0.1:{free_base_port()}", "--source",
        str(tmp_path / "bent.csv"), "--once", "--height", "auto", "--calibration-s", "0.3",
        name="bent",
    )
    assert client.wait(timeout=60) == 2
    log = processes.log(client)
    assert "footfall client: measuring the operator: body size: 0 upright samples" in log
    assert log.count("still measuring") == 1  # said once, not every 0.3 s


def test_balance_options_reach_the_avatar_config():
    import argparse

    from footfall.client.cli import add_arguments, avatar_config

    parser = argparse.ArgumentParser()
    add_arguments(parser)
    default = avatar_config(parser.parse_args(["--source", "figure8"]))
    assert (default.landing_rule, default.standing_com) == ("rhythm", "upper-body")
    paper = avatar_config(parser.parse_args(
        ["--source", "figure8", "--user", "ada", "--landing-rule", "plan",
         "--standing-com", "waist", "--height", "1.6"]))
    assert (paper.landing_rule, paper.standing_com) == ("plan", "waist")
    assert (paper.user, paper.height_m) == ("ada", 1.6)


def test_a_tpose_calibration_waits_for_the_tpose_and_logs_what_it_measured(processes, tmp_path):
    import numpy as np
    from operators import make_operator

    from footfall.client.profile import load_profile
    from footfall.client.sources.csv import write_tracking_csv

    # one second of walking about with the arms down, then the T-pose
    down = make_operator(1.85, arm_scale=1.05, duration_s=1.0, seed=4).recording
    tpose = make_operator(1.85, arm_scale=1.05, pose="tpose", duration_s=3.0).recording
    times = np.concatenate([down.times, tpose.times + down.times[-1] + 0.01])
    positions = np.concatenate([down.positions, tpose.positions])
    orientations = np.concatenate([down.orientations, tpose.orientations])
    write_tracking_csv(tmp_path / "tpose.csv", times, positions, orientations)
    profile = tmp_path / "bo.json"
    log = _run_once(
        processes, str(tmp_path / "tpose.csv"), "--calibrate", "tpose", "--calibration-s", "1",
        "--save-profile", str(profile), name="tpose",
    )
    assert "stand upright with both arms straight out to the sides" in log
    assert "still measuring: T-pose: 0 samples with both arms out" in log
    arm = re.search(r"operator measured: height (\d\.\d+) m, torso \d\.\d+ m, arm (\d\.\d+) m", log)
    assert arm is not None and float(arm.group(1)) == pytest.approx(1.85, rel=0.02)
    saved = load_profile(profile)
    assert float(arm.group(2)) == pytest.approx(saved.arm_length_m, abs=6e-4)
    assert f"wrote the body profile to {profile}" in log
    # the profile again: no measurement, published from the first frame
    log = _run_once(processes, str(tmp_path / "tpose.csv"), "--profile", str(profile),
                    name="again")
    assert "body as given: height 1.8" in log and "measuring the operator" not in log
    ticks = re.search(r"stopped after (\d+) ticks", log)
    assert ticks is not None and int(ticks.group(1)) == len(times)
