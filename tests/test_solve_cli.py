import json
import subprocess
import sys

import numpy as np
import pytest
from capture_cases import P01_PARAMS

from footfall.cli import main
from footfall.solver import cli
from footfall.solver.capture_problem import CaptureProblem

PARAMS = P01_PARAMS
KEYS = {"id", "status", "phi", "lambda", "omega_i", "cost", "boundedness_residual", "iterations"}


def test_solves_a_cps_file_in_a_real_subprocess(shared_data, tmp_path):
    source = shared_data / "cps" / "resampled.json"
    out = tmp_path / "solutions.json"
    result = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "solve", str(source), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "24 problems (17 optimal, 7 infeasible, 0 invalid) with backend fast" in result.stderr
    records = json.loads(out.read_text())
    instances = json.loads(source.read_text())["instances"]
    assert [record["id"] for record in records] == [instance["id"] for instance in instances]
    for record, instance in zip(records, instances, strict=True):
        assert set(record) == KEYS
        n = instance["n"]
        assert len(record["phi"]) == n + 1 and len(record["lambda"]) == n
        if record["status"] == "optimal":
            assert record["phi"][0] == 0.0
            assert abs(record["boundedness_residual"]) <= 1e-9
            reference = np.array(instance["cps"]["phi"])
            error = np.max(np.abs(np.array(record["phi"]) - reference))
            assert error <= 1e-6 * np.max(np.abs(reference))
    without_point = [record for record in records if record["phi"][1] is None]
    assert without_point and all(record["status"] == "infeasible" for record in without_point)


@pytest.mark.parametrize("backend", ["fast", "numpy", "casadi"])
def test_solves_a_plain_list_with_each_backend(tmp_path, capsys, backend):
    source = tmp_path / "problems.json"
    source.write_text(json.dumps([PARAMS, {**PARAMS, "delta": [0.25] * 4}, PARAMS]))
    out = tmp_path / "solutions.json"
    assert main(["solve", str(source), "--out", str(out), "--backend", backend]) == 0
    records = json.loads(out.read_text())
    assert [record["id"] for record in records] == [0, 1, 2]
    assert [len(record["phi"]) for record in records] == [11, 5, 11]
    assert records[0]["status"] == "optimal"
    assert records[0]["phi"] == pytest.approx(records[2]["phi"], abs=0.0)
    assert f"with backend {backend}" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", "is not valid JSON"),
        ('{"a": 1}', "expected an object with 'instances' or a list of params objects"),
        ('"text"', "expected an object with 'instances' or a list of params objects, got str"),
        ('{"instances": 3}', "'instances' must be a list, got int"),
    ],
)
def test_unreadable_files_exit_2_with_a_message(tmp_path, capsys, content, message):
    source = tmp_path / "bad.json"
    source.write_text(content)
    assert main(["solve", str(source), "--out", str(tmp_path / "out.json")]) == 2
    error = capsys.readouterr().err
    assert error.startswith("footfall solve: ")
    assert message in error
    assert "Traceback" not in error
    assert not (tmp_path / "out.json").exists()


@pytest.mark.parametrize(
    ("bad", "reason"),
    [
        ({"id": "x"}, "instance 1 must be an object with 'params'"),
        ({"id": "p", "params": {**PARAMS, "z_f": -1}}, "problem 1 (id 'p'): z_f must be > 0"),
        ({"id": "w", "params": {**PARAMS, "omega_i_min": 5.0, "omega_i_max": 1.0}},
         "problem 1 (id 'w'): "),
        ({"id": "d", "params": {**PARAMS, "delta": [0.5]}}, "problem 1 (id 'd'): delta must have"),
    ],
)
def test_one_bad_problem_is_invalid_and_the_others_are_solved(tmp_path, capsys, bad, reason):
    good = [{"id": f"g{k}", "params": PARAMS} for k in range(3)]
    source = tmp_path / "mixed.json"
    source.write_text(json.dumps({"instances": [good[0], bad, *good[1:]]}))
    out = tmp_path / "out.json"
    assert main(["solve", str(source), "--out", str(out)]) == 1
    records = json.loads(out.read_text())
    assert [record["id"] for record in records] == ["g0", bad.get("id"), "g1", "g2"]
    assert records[1]["status"] == "invalid" and reason in records[1]["reason"]
    assert records[1]["phi"] is None
    expected = main(["solve", str(_write(tmp_path, [PARAMS])), "--out", str(tmp_path / "one")])
    assert expected == 0
    alone = json.loads((tmp_path / "one").read_text())[0]
    for record in (records[0], records[2], records[3]):
        assert record["status"] == alone["status"] and record["phi"] == alone["phi"]
    error = capsys.readouterr().err
    assert "footfall solve: invalid: " + reason in error
    assert "4 problems (3 optimal, 0 infeasible, 1 invalid)" in error


def _write(tmp_path, problems):
    path = tmp_path / "problems.json"
    path.write_text(json.dumps(problems))
    return path


def test_missing_file_and_unwritable_output_exit_2(tmp_path, capsys):
    assert main(["solve", str(tmp_path / "none.json"), "--out", str(tmp_path / "o.json")]) == 2
    assert "cannot read" in capsys.readouterr().err
    source = tmp_path / "problems.json"
    source.write_text(json.dumps([PARAMS]))
    target = tmp_path / "missing-dir" / "o.json"
    assert main(["solve", str(source), "--out", str(target)]) == 2
    assert f"cannot write {target}" in capsys.readouterr().err


def test_help_explains_the_command(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["solve", "--help"])
    assert stop.value.code == 0
    text = capsys.readouterr().out
    assert "PROBLEMS.json" in text and "--backend" in text and "instances" in text


def test_progress_is_reported_between_batches(monkeypatch):
    monkeypatch.setattr(cli, "CHUNK", 2)
    problems = [(k, CaptureProblem.from_params(PARAMS)) for k in range(5)]
    calls = []
    records = cli.solve_all(problems, "fast", lambda done, total: calls.append((done, total)))
    assert calls == [(2, 5), (4, 5), (5, 5)]
    assert [record["id"] for record in records] == list(range(5))
