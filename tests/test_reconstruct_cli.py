from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from motions import trunk_bend

from footfall.cli import main
from footfall.client.sources.csv import write_tracking_csv
from footfall.evaluation.reconstruct_cli import LIKENESS_METRICS, REQUIRED_METRICS
from footfall.evaluation.result import load_result


def test_reconstruct_a_synthetic_motion_in_a_subprocess(tmp_path):
    out, metrics = tmp_path / "run.npz", tmp_path / "metrics.json"
    completed = subprocess.run(
        [sys.executable, "-m", "footfall.cli", "reconstruct", "synthetic:figure8?duration=4",
         "--out", str(out), "--metrics", str(metrics), "--height", "1.7", "--mass", "60"],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert completed.returncode == 0, completed.stderr
    figures = json.loads(metrics.read_text())
    for key in (*REQUIRED_METRICS, *LIKENESS_METRICS):  # the synthetic walk has its feet
        assert key in figures
    assert figures["frames"] == 401
    assert figures["duration_s"] == pytest.approx(4.0)
    assert 0.0 <= figures["contact_stability"] <= 1.0
    assert "truth_steps" in figures  # the synthetic walk carries its ideal feet
    assert json.loads(completed.stdout) == figures
    assert "run [" in completed.stderr  # the progress bar
    result = load_result(out)
    assert len(result.states) == 401
    assert result.skeleton.height_m == 1.7
    assert result.metrics["steps"] == figures["steps"]


def test_reconstruct_a_csv_with_feet_reports_truth_and_writes_bvh(tmp_path, capsys):
    import importlib.util

    from footfall.client.sources import load_recording

    recording = load_recording("synthetic:standing?duration=2")
    truth = recording.truth.copy()
    truth[:, 0] = [0.0, 0.1, 0.07]
    truth[:, 1] = [0.0, -0.1, 0.07]
    truth[:, 2] = [0.15, 0.1, 0.0]
    truth[:, 3] = [0.15, -0.1, 0.0]
    path = tmp_path / "clip.csv"
    write_tracking_csv(path, recording.times, recording.positions, recording.orientations, truth)
    out, metrics, bvh = tmp_path / "clip.npz", tmp_path / "m.json", tmp_path / "clip.bvh"
    with_bvh = importlib.util.find_spec("footfall.client.bvh_export") is not None
    extra = ["--bvh", str(bvh)] if with_bvh else []
    code = main(["reconstruct", str(path), "--method", "capture-point", "--out", str(out),
                 "--metrics", str(metrics), "--quiet", *extra])
    assert code == 0
    figures = json.loads(metrics.read_text())
    assert figures["truth_steps"] == 0
    assert "landing_error_mean_m" in figures
    if with_bvh:
        assert bvh.read_text().startswith("HIERARCHY")
    assert load_result(out).states[0].method == "capture-point"


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["missing.csv", "--out", "x.npz"], "footfall reconstruct: missing.csv: no such file"),
        (["figure8", "--out", "x.txt"], "footfall reconstruct: --out: expected a .npz file name"),
        (["figure8", "--out", "x.npz", "--height", "9"],
         "footfall reconstruct: error: argument --height: expected a height in m within "
         "(0.5, 2.5), or 'auto', got '9'"),
    ],
)
def test_bad_input_exits_2_with_a_message(tmp_path, monkeypatch, capsys, arguments, message):
    monkeypatch.chdir(tmp_path)
    try:
        code = main(["reconstruct", *arguments])
    except SystemExit as error:  # argparse's own errors
        code = error.code
    assert code == 2
    error = capsys.readouterr().err
    assert message in error
    assert "Traceback" not in error


def test_by_default_the_avatar_is_sized_from_the_recording(tmp_path, capsys):
    from footfall.client.calibration import standing_waist_fraction
    from footfall.client.sources.synthetic import PELVIS_FRACTION

    out, metrics = tmp_path / "run.npz", tmp_path / "metrics.json"
    assert main(["reconstruct", "synthetic:standing?height=1.6&duration=3", "--out", str(out),
                 "--metrics", str(metrics), "--quiet"]) == 0
    figures = json.loads(metrics.read_text())
    expected = PELVIS_FRACTION * 1.6 / standing_waist_fraction()
    assert figures["height_m"] == pytest.approx(expected, rel=0.015)
    assert 0.55 < figures["torso_length_m"] < 0.7
    assert load_result(out).skeleton.height_m == pytest.approx(figures["height_m"])
    error = capsys.readouterr().err
    assert f"footfall reconstruct: height {figures['height_m']:.3f} m, torso " in error
    assert 0.45 < figures["arm_length_m"] < 0.75 and 0.25 < figures["shoulder_width_m"] < 0.45
    assert figures["upper_body_error_p95_m"] < 0.02
    assert "from 301 upright of 301 samples" in error
    # a recording that never stands upright (the head tracker below the waist) is refused
    from footfall.client.sources import load_recording

    recording = load_recording("synthetic:standing?duration=2")
    positions = recording.positions.copy()
    positions[:, 0, 2] = positions[:, 3, 2] - 0.1
    write_tracking_csv(tmp_path / "upside.csv", recording.times, positions)
    assert main(["reconstruct", str(tmp_path / "upside.csv"), "--out", str(out),
                 "--height", "auto", "--quiet"]) == 2
    assert capsys.readouterr().err.startswith(
        "footfall reconstruct: measuring the operator: body size: 0 upright samples"
    )
    # without auto, the height given and no fitted torso
    assert main(["reconstruct", "synthetic:standing?height=1.6&duration=1", "--out", str(out),
                 "--metrics", str(metrics), "--height", "1.6", "--quiet"]) == 0
    figures = json.loads(metrics.read_text())
    assert figures["height_m"] == 1.6 and figures["torso_length_m"] is None
    assert figures["arm_length_m"] is None


def test_help_explains_the_command(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["reconstruct", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    assert "--method {cps,cps-fixed,capture-point,procedural}" in text
    assert "--bvh" in text and "--metrics" in text


def test_reconstruct_landing_rule_reaches_the_gait(tmp_path, capsys):
    # the same 8 s walk with both rules: the plan rule lands at t_c (~0: the
    # 0.3 s minimum, or a fallback step's 0.35 s), the transfer rule waits for the
    # walker's weight transfer (measured 0.391 s and 0.439 s mean)
    durations = {}
    for rule in ("transfer", "plan"):
        out = tmp_path / f"{rule}.npz"
        code = main(["reconstruct", "synthetic:figure8?duration=8", "--out", str(out),
                     "--landing-rule", rule, "--quiet"])
        assert code == 0
        durations[rule] = json.loads(capsys.readouterr().out)["step_duration_mean_s"]
    assert durations["plan"] < 0.40
    assert durations["transfer"] > durations["plan"] + 0.03
    with pytest.raises(SystemExit):
        main(["reconstruct", "synthetic:figure8", "--out", str(tmp_path / "x.npz"),
              "--landing-rule", "whenever"])


def test_reconstruct_standing_com_reaches_the_avatar(tmp_path, capsys):
    # a trunk bend over planted feet, as a tracking CSV: only the waist-only
    # standing test steps
    bend = trunk_bend()
    recording = tmp_path / "bend.csv"
    write_tracking_csv(recording, np.array([f.time_s for f in bend]),
                       np.stack([f.positions for f in bend]))
    steps = {}
    for choice in ("upper-body", "waist"):
        code = main(["reconstruct", str(recording), "--out", str(tmp_path / f"{choice}.npz"),
                     "--standing-com", choice, "--quiet"])
        assert code == 0
        steps[choice] = json.loads(capsys.readouterr().out)["steps"]
    assert steps["upper-body"] == 0
    assert steps["waist"] >= 2
    with pytest.raises(SystemExit):
        main(["reconstruct", str(recording), "--out", str(tmp_path / "x.npz"),
              "--standing-com", "feet"])


def test_plots_draw_the_run_as_eval_does(tmp_path, capsys):
    plots = tmp_path / "plots"
    assert main(["reconstruct", "synthetic:figure8-height?duration=6", "--method",
                 "capture-point", "--out", str(tmp_path / "walk.npz"), "--plots", str(plots),
                 "--quiet"]) == 0
    names = {"walk_zmp.png", "walk_stability.png", "walk_com_height.png"}
    assert {path.name for path in plots.iterdir()} == names
    assert all((plots / name).stat().st_size > 1000 for name in names)
    assert f"footfall reconstruct: wrote {plots / 'walk_zmp.png'}" in capsys.readouterr().err
    # a run at a steady height has no CoM height figure
    assert main(["reconstruct", "synthetic:standing?duration=2", "--out",
                 str(tmp_path / "stand.npz"), "--plots", str(plots), "--quiet"]) == 0
    assert {path.name for path in plots.glob("stand_*")} == {"stand_zmp.png", "stand_stability.png"}


def test_a_measured_body_is_saved_once_and_reused(tmp_path, capsys):
    from operators import make_operator

    from footfall.client.profile import VR_TRACKERS, load_profile

    operator = make_operator(1.68, arm_scale=1.05, offsets=VR_TRACKERS, pose="tpose")
    recording = operator.recording
    clip = tmp_path / "ann.csv"
    write_tracking_csv(clip, recording.times, recording.positions, recording.orientations)
    out, metrics, profile = tmp_path / "run.npz", tmp_path / "m.json", tmp_path / "ann.json"
    # worn VR kit in a file: the hand and belt offsets are given, the headset's measured
    assert main(["reconstruct", str(clip), "--out", str(out), "--metrics", str(metrics),
                 "--calibrate", "tpose", "--hand-offset", "0,0.07,-0.03",
                 "--waist-offset=-0.10,0,0.08", "--save-profile", str(profile),
                 "--quiet"]) == 0
    error = capsys.readouterr().err
    assert f"footfall reconstruct: wrote {profile}" in error
    saved = load_profile(profile)
    assert saved.height_m == pytest.approx(1.68, rel=0.02)
    assert saved.arm_length_m == pytest.approx(operator.arm_length_m, rel=0.02)
    assert np.allclose(saved.offsets.head_m, VR_TRACKERS.head_m, atol=0.01)
    first = json.loads(metrics.read_text())
    assert first["upper_body_error_p95_m"] < 0.02
    # reused: no measurement, the same body
    assert main(["reconstruct", str(clip), "--out", str(out), "--metrics", str(metrics),
                 "--profile", str(profile), "--quiet"]) == 0
    assert "footfall reconstruct: body height 1.6" in capsys.readouterr().err
    again = json.loads(metrics.read_text())
    for name in ("height_m", "torso_length_m", "arm_length_m", "shoulder_width_m"):
        assert again[name] == pytest.approx(first[name], rel=1e-12)
    assert again["upper_body_error_p95_m"] == pytest.approx(first["upper_body_error_p95_m"])


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--profile", "missing.json"], "footfall reconstruct: missing.json: cannot read"),
        (["--profile", "PROFILE", "--height", "1.7"],
         "footfall reconstruct: --profile and --height: give one"),
        (["--head-offset", "0,0"], "argument --head-offset: expected X,Y,Z in m"),
        (["--calibrate", "star"], "argument --calibrate: invalid choice: 'star'"),
        (["--mass", "5"], "mass_kg: expected a number in [10, 300], got 5.0"),
    ],
)
def test_bad_body_options_get_one_line(tmp_path, capsys, arguments, message):
    profile = tmp_path / "p.json"
    profile.write_text('{"format": "footfall-profile", "version": 1, "height_m": 1.7}')
    arguments = [str(profile) if a == "PROFILE" else a for a in arguments]
    try:
        code = main(["reconstruct", "synthetic:standing?duration=1", "--out",
                     str(tmp_path / "r.npz"), "--quiet", *arguments])
    except SystemExit as error:
        code = error.code
    assert code == 2
    error = capsys.readouterr().err
    assert message in error and "Traceback" not in error
