import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from network_helpers import REPO


def test_bench_network_writes_the_promised_keys(tmp_path):
    out = tmp_path / "bench.json"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "footfall.cli",
            "bench",
            "network",
            "--clients",
            "2",
            "--rate",
            "20",
            "--seconds",
            "1",
            "--warmup",
            "0.5",
            "--json",
            str(out),
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    for key in ("latency_ms_p50", "latency_ms_p99", "lost", "server_cpu_fraction"):
        assert isinstance(data[key], int | float), key
    assert (
        data["sent"] > 0
        and data["received"] + data["lost"] - data["dropped_at_clients"] == data["sent"]
    )
    assert data["server_rejected"] == {}  # the generated states are all valid


def test_bench_network_refuses_bad_options():
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "network", "--clients", "0"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and "expected 1..1000 clients" in result.stderr


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--seconds", "inf"], "expected 1..1000 clients, 0 < rate <= 1000, 0 < seconds <= 3600"),
        (["--rate", "nan"], "expected 1..1000 clients, 0 < rate <= 1000, 0 < seconds <= 3600"),
        (["--warmup", "inf"], "expected 1 <= generators <= clients, 0.5 s <= warm-up <= 600 s"),
        (["--pairs", "2"], "--pairs K needs --hostile N and 1 <= K <= 20"),
        (["--pairs", "21", "--hostile", "1"], "--pairs K needs --hostile N and 1 <= K <= 20"),
    ],
)
def test_bench_network_refuses_endless_or_nan_durations(arguments, message, capsys):
    from footfall.server import bench

    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    assert bench.run(parser.parse_args(arguments)) == 2  # inf ran for ever
    assert capsys.readouterr().err.strip() == f"footfall bench network: {message}"


def test_cost_only_pushes_every_state_through_the_real_ingest_path():
    from footfall.server.bench import measure_cost

    result = measure_cost(clients=3, ticks=20, segments=21)
    assert result["states"] == 60 and result["rejected"] == {}
    assert result["server_cpu_us_per_state"] > 0


def _server_processes(port: int) -> list[int]:
    """Pids of live processes whose command line is ``... server --port PORT ...``."""
    wanted = ["server", "--port", str(port)]
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().decode(errors="replace").split("\0")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z" and any(argv[k : k + 3] == wanted for k in range(len(argv))):
            found.append(int(entry.name))
    return found


def _bench_processes(session: int) -> list[int]:
    """Pids of live processes of the bench's session (the bench was its leader)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[3]) == session:  # field 6 of stat: the session id
            found.append(int(entry.name))
    return found


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")
@pytest.mark.parametrize("stop_signal", [signal.SIGTERM, signal.SIGKILL])
def test_a_stopped_bench_leaves_no_server_behind(stop_signal):
    # Regression: a bench ended by SIGTERM or SIGKILL left its server subprocess running.
    bench = subprocess.Popen(
        [sys.executable, "-m", "footfall.cli", "bench", "network", "--clients", "2",
         "--rate", "10", "--seconds", "60", "--generators", "1"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )
    try:
        assert bench.stderr is not None
        line = bench.stderr.readline()  # "bench network: ... server on tcp://127.0.0.1:PORT"
        port = int(line.rsplit(":", 1)[1])
        deadline = time.monotonic() + 30
        while not _server_processes(port) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _server_processes(port), line
        bench.send_signal(stop_signal)
        bench.wait(timeout=30)
        deadline = time.monotonic() + 15
        while _server_processes(port) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _server_processes(port)
        while _bench_processes(bench.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _bench_processes(bench.pid)  # nor its load generators
    finally:
        if bench.poll() is None:
            os.killpg(bench.pid, signal.SIGKILL)
            bench.wait(timeout=10)
        if bench.stderr is not None:
            bench.stderr.close()



@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux only")
def test_a_soak_stopped_by_sigterm_cleans_up_and_exits():
    # Regression: a soak asked to stop hung for ever in its ZeroMQ context's term()
    # (a socket left open).
    soak = subprocess.Popen(
        [sys.executable, "-m", "footfall.cli", "bench", "soak", "--minutes", "1",
         "--clients", "4", "--generators", "2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    try:
        assert soak.stderr is not None
        line = soak.stderr.readline()  # "bench soak: ... server on tcp://127.0.0.1:PORT"
        port = int(line.rsplit(":", 1)[1])
        assert _server_processes(port), line
        time.sleep(2.0)  # streaming, every socket open
        soak.send_signal(signal.SIGTERM)
        soak.wait(timeout=60)
        deadline = time.monotonic() + 15
        while (_server_processes(port) or _bench_processes(soak.pid)) and (
            time.monotonic() < deadline
        ):
            time.sleep(0.05)
        assert not _server_processes(port) and not _bench_processes(soak.pid)
    finally:
        if soak.poll() is None:
            os.killpg(soak.pid, signal.SIGKILL)
            soak.wait(timeout=10)
        if soak.stderr is not None:
            soak.stderr.close()

def test_a_stalled_generator_skips_the_ticks_it_missed_instead_of_bursting_them():
    # Regression: a generator stopped for the soak's cut sent its 3 s of missed states
    # at once on resume; the server's budget dropped ~50 a user, counted as lost.
    import multiprocessing

    import zmq
    from network_helpers import free_base_port

    from footfall.server.bench import CATCH_UP_S, _generate

    port = free_base_port()
    rate_hz, seconds = 100.0, 3.0
    start_at = time.time() + 1.0
    stop_at = start_at + seconds
    fork = multiprocessing.get_context("fork")
    receiver, sender = fork.Pipe(duplex=False)
    generator = fork.Process(
        target=_generate,
        args=(f"tcp://127.0.0.1:{port}", ["bench-a"], [0.0], rate_hz, 21, start_at, stop_at,
              sender),
        daemon=True,
    )  # fmt: skip
    generator.start()
    context = zmq.Context()
    router = context.socket(zmq.ROUTER)
    router.setsockopt(zmq.LINGER, 0)
    router.bind(f"tcp://127.0.0.1:{port}")
    arrivals: list[float] = []
    try:
        while time.time() < start_at + 0.5:
            if router.poll(20, zmq.POLLIN):
                router.recv_multipart()
                arrivals.append(time.time())
        assert generator.pid is not None
        os.kill(generator.pid, signal.SIGSTOP)
        time.sleep(1.0)
        resumed = time.time()
        os.kill(generator.pid, signal.SIGCONT)
        while time.time() < stop_at + 1.0 and not receiver.poll(0):
            if router.poll(20, zmq.POLLIN):
                router.recv_multipart()
                arrivals.append(time.time())
        assert receiver.poll(10.0), "the generator did not report"
        report = receiver.recv()
    finally:
        generator.join(timeout=10)
        router.close(linger=0)
        context.term()
    burst = sum(1 for t in arrivals if resumed <= t < resumed + 0.05)
    assert burst <= CATCH_UP_S * rate_hz + 5, f"{burst} states within 50 ms of the resume"
    assert report["skipped"] >= (1.0 - CATCH_UP_S) * rate_hz - 10  # the stalled second's ticks
    ((sequences, _),) = report["sent"]
    assert np.array_equal(sequences, np.arange(sequences.size))  # numbered without gaps
    assert sequences.size + report["skipped"] == pytest.approx(rate_hz * seconds, abs=5)

def test_load_generator_sends_real_states_per_client_connection_at_the_rate():
    # the load must stay honest however cheap the generator is: one ZeroMQ
    # connection per simulated client, every state complete and valid, each
    # client at its rate, stamped when sent, and reported as sent exactly
    import multiprocessing

    import zmq
    from network_helpers import free_base_port

    from footfall.proto.footfall.v1 import footfall_pb2 as pb
    from footfall.server.bench import _generate
    from footfall.server.validation import as_view, check_state

    port = free_base_port()
    users, rate_hz, seconds = ["bench-a", "bench-b", "bench-c"], 50.0, 1.0
    start_at = time.time() + 1.0
    stop_at = start_at + seconds
    fork = multiprocessing.get_context("fork")
    receiver, sender = fork.Pipe(duplex=False)
    generator = fork.Process(  # forked before this process has a ZeroMQ context
        target=_generate,
        args=(
            f"tcp://127.0.0.1:{port}",
            users,
            [0.0, 1 / 3, 2 / 3],
            rate_hz,
            21,
            start_at,
            stop_at,
            sender,
        ),
        daemon=True,
    )
    generator.start()
    context = zmq.Context()
    router = context.socket(zmq.ROUTER)
    router.setsockopt(zmq.LINGER, 0)
    router.bind(f"tcp://127.0.0.1:{port}")
    received: dict[bytes, list] = {}
    try:
        deadline = stop_at + 2.0
        while time.time() < deadline and not receiver.poll(0):
            if router.poll(50, zmq.POLLIN):
                identity, payload = router.recv_multipart()
                received.setdefault(identity, []).append((time.time(), payload))
        assert receiver.poll(10.0), "the generator did not report"
        report = receiver.recv()
        while router.poll(200, zmq.POLLIN):  # what was still in flight
            identity, payload = router.recv_multipart()
            received.setdefault(identity, []).append((time.time(), payload))
    finally:
        generator.join(timeout=10)
        router.close(linger=0)
        context.term()
    assert report["users"] == users and report["dropped"] == 0
    assert len(received) == len(users)  # one connection per client
    for messages in received.values():
        first = pb.ClientMessage.FromString(messages[0][1])
        assert first.WhichOneof("body") == "skeleton"
        user = first.skeleton.user
        sequences, stamps = report["sent"][users.index(user)]
        states = [pb.ClientMessage.FromString(payload).state for _, payload in messages[1:]]
        assert [state.user for state in states] == [user] * len(states)
        assert [state.sequence for state in states] == list(range(len(states)))
        assert list(sequences) == list(range(len(states)))  # all sent, all arrived, in order
        assert [state.send_time_s for state in states] == list(stamps)
        assert all(state.tracking_time_s == state.send_time_s for state in states)
        arrivals = [arrived for arrived, _ in messages[1:]]
        assert all(  # stamped before it was sent, so before it arrived
            state.send_time_s <= arrived for state, arrived in zip(states, arrivals, strict=True)
        )
        assert abs(len(states) - rate_hz * seconds) <= 2  # its rate, no burst of extras
        assert all(start_at <= stamp < stop_at + 0.01 for stamp in stamps)
        assert check_state(as_view(states[-1]), 21, 52) is None


@pytest.mark.parametrize("rate_hz", [7.3, 20.0, 100.0, 333.0, 1000.0])
@pytest.mark.parametrize("seconds", [0.5, 1.37, 13.0])
def test_the_arrays_have_room_for_every_sequence_a_client_can_send(rate_hz, seconds):
    # the generators and the bench viewer size their per-client arrays with one
    # function, so a sequence the one can send always has a slot in the other
    from footfall.server.bench import _capacity

    start_at = 1_700_000_000.123
    stop_at = start_at + seconds
    period = 1.0 / rate_hz
    sends = sum(1 for k in range(10**5) if start_at + k * period < stop_at)
    assert sends < _capacity(start_at, stop_at, rate_hz)


def test_bench_network_floods_from_hostile_connections_and_counts_them(tmp_path):
    out = tmp_path / "bench.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "network", "--clients", "2", "--rate",
         "20", "--seconds", "1", "--warmup", "0.5", "--hostile", "1", "--json", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert data["hostile_connections"] == 1 and data["hostile_sent"] > 1000
    rejected = data["server_rejected"]
    assert rejected["flood"] > 0 and rejected["malformed"] > 0  # over budget, and within it
    assert data["lost"] == 0  # the two clients lost nothing to the flood
    assert "1 flooding connections" in result.stderr
    assert data["server_to_viewer_ms_p99"] >= 0 and data["server_updates_received"] > 0
    assert 0 <= data["server_cpu_io_thread_fraction"] <= data["server_cpu_fraction"]


def test_bench_network_pairs_alternate_runs_without_and_with_the_flood(tmp_path):
    # Regression: with both runs of a pair in one process, the flooded run lost a
    # client's states at random; each run now has a process of its own.
    out = tmp_path / "pairs.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "network", "--clients", "2", "--rate",
         "20", "--seconds", "1", "--warmup", "0.5", "--hostile", "1", "--pairs", "1",
         "--json", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=180,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    (pair,) = data["pairs"]
    assert pair["without"]["hostile_sent"] == 0 and pair["with"]["hostile_sent"] > 1000
    assert pair["server_rejected"]["flood"] > 0
    ratio = pair["with"]["latency_ms_p99"] / pair["without"]["latency_ms_p99"]
    assert pair["p99_ratio"] == pytest.approx(ratio, abs=1e-3)
    assert data["p99_ratio_median"] == data["p99_ratio_worst"] == pair["p99_ratio"]
    assert data["lost"] == 0
    assert data["meets_target"] == (pair["p99_ratio"] <= 1.5)
    # the flood-free run comes first, so its server is the first one announced
    announced = [line for line in result.stderr.splitlines() if "server on" in line]
    assert len(announced) == 2 and "flooding" not in announced[0] and "flooding" in announced[1]


def test_a_flood_sent_to_a_sink_loads_the_machine_not_the_server(tmp_path):
    out = tmp_path / "bench.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "network", "--clients", "2", "--rate",
         "20", "--seconds", "1", "--warmup", "0.5", "--hostile", "1", "--hostile-target",
         "sink", "--json", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=120,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    assert data["hostile_target"] == "sink" and data["hostile_sent"] > 1000
    assert not data["server_rejected"]  # none of it reached the server
    assert data["lost"] == 0


def test_a_one_minute_soak_with_faults_loses_nothing_outside_its_outages(tmp_path):
    """The CI soak: 64 operators for 1 min, clients and the server restarted, a cut, a flood."""
    out = tmp_path / "soak.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "bench", "soak", "--minutes", "1",
         "--json", str(out)],
        cwd=REPO, capture_output=True, text=True, timeout=240,
    )
    assert result.returncode == 0, result.stderr
    data = json.loads(out.read_text())
    kinds = [fault["kind"] for fault in data["faults"]]
    assert kinds.count("server restart") == 2 and "network cut" in kinds
    assert kinds.count("client restart") >= 3
    assert data["states_sent_outside_outages"] > 64 * 100 * 30  # most of the minute counted
    assert data["states_lost_outside_outages"] == 0
    assert all(fault["back_after_s"] is not None for fault in data["faults"])  # every one back
    assert len(data["server_lifetimes"]) == 3
    assert all(life["rss_mb_start"] > 0 and life["rss_mb_end"] > 0
               for life in data["server_lifetimes"])
    assert data["hostile_sent"] > 0 and data["server_rejected_last_lifetime"]["malformed"] > 0


def test_a_real_clients_missing_ticks_count_as_lost_only_outside_the_outages():
    from footfall.server.soak import _real_client_losses

    times = np.full(50, np.nan)
    times[:40] = 100.0 + 0.01 * np.arange(40)  # ticks 0..39 sent at 100 Hz from t = 100 s
    times[[5, 6, 30]] = np.nan  # 5 and 6 missing outside any outage, 30 inside one

    def in_outage(user, stamps):
        return (stamps >= 100.295) & (stamps <= 100.305) if user == "cleo" else stamps < 0

    seen = {("cleo", "s1"): (times, 1000), ("soak-000", "x"): (np.full(5, 1.0), 0)}
    sent, lost, lost_at = _real_client_losses(seen, {"cleo"}, in_outage, 100.0, 200.0)
    assert (sent, lost) == (39, 2)  # 40 ticks, one inside the outage; the generator not counted
    assert lost_at == pytest.approx([100.05, 100.06])  # interpolated from the neighbours
    sent, lost, lost_at = _real_client_losses(seen, {"cleo"}, in_outage, 100.1, 200.0)
    assert (sent, lost, lost_at) == (29, 0, [])  # ticks sent before the soak began do not count
