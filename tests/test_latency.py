"""Motion-to-photon bookkeeping (footfall.latency), then measured through real processes."""

import json
import math
from types import SimpleNamespace

import pytest
from network_helpers import free_base_port, wait_for

from footfall.latency import STAGES, LatencyTracker, percentiles

SOURCE = "synthetic:figure8?duration=600"


def drawn(session, sequence):
    return SimpleNamespace(session_id=session, sequence=sequence)


def test_each_stage_is_the_difference_of_its_stamps():
    tracker = LatencyTracker()
    # sample 100.000, sent 100.004, forwarded 100.005, received 100.007, frame done 100.020
    tracker.received("ann", "s", 1, 100.000, 100.004, 100.005, 100.007)
    tracker.drawn({"ann": drawn("s", 1)}, 100.020)
    stages = tracker.summary()["stages"]
    expected = {
        "tracking_to_publish": 4.0,
        "publish_to_server": 1.0,
        "server_to_viewer": 2.0,
        "receipt_to_frame": 13.0,
        "motion_to_photon": 20.0,
    }
    for name in STAGES:
        assert stages[name]["samples"] == 1
        assert stages[name]["p50_ms"] == pytest.approx(expected[name], abs=1e-3)


def test_only_the_first_frame_showing_a_state_times_it():
    tracker = LatencyTracker()
    tracker.received("ann", "s", 1, 10.0, 10.001, 10.002, 10.003)
    tracker.received("ann", "s", 1, 10.0, 10.001, 10.010, 10.011)  # repeated by a full scene
    for done in (10.010, 10.020, 10.030):  # drawn three times
        tracker.drawn({"ann": drawn("s", 1)}, done)
    summary = tracker.summary()
    assert summary["drawn_states"] == 1
    assert summary["stages"]["motion_to_photon"]["max_ms"] == pytest.approx(10.0, abs=1e-3)


def test_states_replaced_before_any_frame_are_counted_not_timed():
    tracker = LatencyTracker()
    for sequence in range(1, 5):
        tracker.received("ann", "s", sequence, 1.0 + sequence, 1.0 + sequence, 1.0 + sequence,
                         1.0 + sequence)  # fmt: skip
    tracker.drawn({"ann": drawn("s", 4)}, 6.0)
    tracker.drawn({"ann": drawn("s", 3)}, 6.5)  # an older state: not the one waiting
    summary = tracker.summary()
    assert summary["superseded_states"] == 3 and summary["drawn_states"] == 1


def test_a_new_session_starts_its_sequence_again_and_users_are_apart():
    tracker = LatencyTracker()
    tracker.received("ann", "s1", 50, 1.0, 1.001, 1.002, 1.003)
    tracker.drawn({"ann": drawn("s1", 50)}, 1.01)
    tracker.received("ann", "s2", 1, 2.0, 2.001, 2.002, 2.003)  # a restarted client
    tracker.received("ben", "b", 1, 0.0, 2.001, 2.002, 2.003)  # no sample stamp
    tracker.drawn({"ann": drawn("s2", 1), "ben": drawn("b", 1)}, 2.02)
    summary = tracker.summary()
    assert summary["drawn_states"] == 3
    assert summary["users"]["ann"]["motion_to_photon"]["samples"] == 2
    ben = summary["users"]["ben"]
    assert ben["tracking_to_publish"]["samples"] == 0  # unknown, not zero
    assert ben["motion_to_photon"]["p50_ms"] == pytest.approx(19.0, abs=1e-3)  # from its send


def test_percentiles_of_nothing_are_empty_not_zero():
    empty = percentiles(__import__("numpy").zeros(0))
    assert empty["samples"] == 0 and math.isnan(empty["p99_ms"])


def test_a_headless_viewer_times_what_it_draws_and_the_probe_per_avatar(tmp_path, processes):
    from footfall.server import transport
    from footfall.server.probe_cli import query

    base = free_base_port()
    processes.start("server", "--port", str(base), name="server")
    processes.start(
        "client", "--server", f"127.0.0.1:{base}", "--user", "ann", "--source", SOURCE,
        "--height", "1.7", name="ann",
    )
    address = transport.ServerAddress("127.0.0.1", base)
    wait_for(
        lambda: (reply := query(address, 2.0)) and any(a.has_skeleton for a in reply.avatars),
        60, "ann streaming",
    )
    probe = processes.start(
        "probe", "--server", f"127.0.0.1:{base}", "--seconds", "2", "--json", name="probe"
    )
    assert probe.wait(timeout=60) == 0
    report = probe_json(processes, probe)
    avatar = next(a for a in report["avatars"] if a["user"] == "ann")
    assert set(avatar["latency_ms"]) == {
        "tracking_to_publish", "publish_to_server", "server_to_viewer"
    }
    assert avatar["latency_ms"]["tracking_to_publish"]["samples"] > 0
    out = tmp_path / "latency.json"
    viewer = processes.start(
        "viewer", "--server", f"127.0.0.1:{base}", "--headless", "--seconds", "3",
        "--fps", "60", "--samples", "0", "--width", "320", "--height", "240",
        "--snapshot", str(tmp_path / "last.png"), "--latency", str(out), "--wait", "60",
        name="viewer",
    )
    assert viewer.wait(timeout=120) == 0, processes.log(viewer)
    assert "motion-to-photon p50" in processes.log(viewer)
    summary = json.loads(out.read_text())
    assert summary["drawn_states"] >= 10
    ann = summary["users"]["ann"]
    for name in STAGES:
        assert ann[name]["samples"] == summary["drawn_states"]
        assert ann[name]["p50_ms"] >= -1.0  # one clock: no stage runs backwards
    total = ann["motion_to_photon"]["p50_ms"]
    assert max(ann[name]["p50_ms"] for name in STAGES[:-1]) <= total < 1000.0


def test_latency_needs_a_live_headless_viewer(tmp_path, processes):
    viewer = processes.start(
        "viewer", str(tmp_path / "none.npz"), "--snapshot", str(tmp_path / "x.png"),
        "--latency", str(tmp_path / "l.json"), name="viewer",
    )
    assert viewer.wait(timeout=60) == 2
    assert "--latency: only for a headless viewer of a live server" in processes.log(viewer)


def probe_json(processes, probe):
    """The JSON a probe printed (its log holds its standard output and error)."""
    text = processes.log(probe)
    return json.loads(text[text.index("{") : text.rindex("}") + 1])


def test_bench_latency_reports_its_run_and_refuses_bad_counts(tmp_path, processes):
    out = tmp_path / "bench.json"
    bench = processes.start(
        "bench", "latency", "--operators", "3", "--seconds", "2", "--width", "320",
        "--height", "240", "--json", str(out), name="bench",
    )
    assert bench.wait(timeout=300) == 0, processes.log(bench)
    data = json.loads(out.read_text())
    assert [run["operators"] for run in data["runs"]] == [3]
    for run in data["runs"]:
        assert run["drawn_states"] >= 5 and run["frames"] >= 5
        total = run["all_operators"]["motion_to_photon"]
        assert total["samples"] == run["drawn_states"] and total["p50_ms"] > 0
        assert run["real_client"]["tracking_to_publish"]["samples"] > 0
    assert "motion-to-photon" in processes.log(bench) and data["cpu_count"] >= 1
    bad = processes.start("bench", "latency", "--operators", "0", name="bad")
    assert bad.wait(timeout=60) == 2 and "--operators: expected counts" in processes.log(bad)


def test_operator_counts_are_read_in_order():
    from footfall.latency_bench import _counts

    assert _counts("1,16,64") == [1, 16, 64] and _counts("3") == [3]
    for bad in ("", "0", "1,300", "x"):
        with pytest.raises(ValueError):
            _counts(bad)
