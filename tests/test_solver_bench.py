import json
import math

from footfall.cli import main


def test_bench_writes_the_figures(tmp_path, capsys):
    out = tmp_path / "bench.json"
    code = main(["bench", "solver", "--backends", "fast", "--repeats", "1", "--json", str(out)])
    assert code == 0
    figures = json.loads(out.read_text())
    for key in (
        "single_us_median",
        "single_us_p99",
        "batch1_us_per_problem",
        "batch16_us_per_problem",
        "batch64_us_per_problem",
        "batch256_us_per_problem",
        "n20_over_n10",
        "iterations_median",
    ):
        assert math.isfinite(figures[key]) and figures[key] > 0, key
    assert figures["single_us_p99"] >= figures["single_us_median"]
    assert "us/problem" in capsys.readouterr().out


def test_bench_uses_generated_instances_without_data(tmp_path, capsys):
    code = main(
        ["bench", "solver", "--backends", "fast", "--repeats", "1", "--data", str(tmp_path)]
    )
    assert code == 0
    assert "generated (50 feasible instances" in capsys.readouterr().out


def test_bench_rejects_unknown_backends(capsys):
    assert main(["bench", "solver", "--backends", "fast,nope"]) == 2
    assert "--backends must list names from fast, numpy, casadi" in capsys.readouterr().err
