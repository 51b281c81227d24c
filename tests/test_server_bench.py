import argparse
import json
import subprocess
import sys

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
    ],
)
def test_bench_network_refuses_endless_or_nan_durations(arguments, message, capsys):
    from server import bench

    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    assert bench.run(parser.parse_args(arguments)) == 2  # inf ran for ever
    assert capsys.readouterr().err.strip() == f"footfall bench network: {message}"


def test_cost_only_pushes_every_state_through_the_real_ingest_path():
    from server.bench import measure_cost

    result = measure_cost(clients=3, ticks=20, segments=21)
    assert result["states"] == 60 and result["rejected"] == {}
    assert result["server_cpu_us_per_state"] > 0
