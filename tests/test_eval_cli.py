from __future__ import annotations

import json

import numpy as np
import pytest

from footfall.cli import main
from footfall.client.sources import load_recording
from footfall.client.sources.csv import write_tracking_csv
from footfall.evaluation.eval_cli import (
    clip_experiments,
    report,
    seed_spread,
    synthetic_experiments,
    target_checks,
)
from footfall.evaluation.eval_plots import running_fraction


def _quiet_clip(tmp_path):
    """A data folder holding one 2 s standing clip, ``quiet.csv``."""
    data = tmp_path / "data"
    data.mkdir()
    recording = load_recording("synthetic:standing?duration=2")
    write_tracking_csv(data / "quiet.csv", recording.times, recording.positions,
                       recording.orientations)
    return data


def test_eval_runs_experiments_and_clips_with_every_method(tmp_path, capsys):
    data = _quiet_clip(tmp_path)
    (data / "quiet.json").write_text(json.dumps({"kind": "b: standing", "steps_total": 0}))
    out = tmp_path / "eval"
    code = main(["eval", "--out", str(out), "--data", str(data), "--duration", "2",
                 "--only", "ideal-double-loop", "double-loop-height", "quiet", "--height", "1.75"])
    assert code == 0
    document = json.loads((out / "results.json").read_text())
    names = [experiment["name"] for experiment in document["experiments"]]
    assert names == ["ideal-double-loop", "double-loop-height", "quiet"]
    for experiment in document["experiments"]:
        assert set(experiment["runs"]) == {"cps", "cps-fixed", "capture-point", "procedural"}
        for metrics in experiment["runs"].values():
            assert 0.0 <= metrics["contact_stability"] <= 1.0
    assert document["experiments"][2]["kind"] == "standing"
    assert document["experiments"][2]["paper"] == "5.2 motion-capture standing"
    text = (out / "report.md").read_text()
    assert "| ideal-double-loop | walking | 5.1 ideal double loop | 1.75 | cps |" in text
    assert "## Targets (cps)" in text
    for name in ("ideal-double-loop_zmp.png", "ideal-double-loop_stability.png",
                 "double-loop-height_com_height.png", "quiet_zmp.png", "contact_stability.png"):
        assert (out / name).stat().st_size > 1000
    assert "[1/12] ideal-double-loop cps [" in capsys.readouterr().err


def test_eval_measures_each_recording_by_default(tmp_path):
    from footfall.client.calibration import standing_waist_fraction
    from footfall.client.sources.synthetic import PELVIS_FRACTION

    data = _quiet_clip(tmp_path)
    out = tmp_path / "eval"
    code = main(["eval", "--out", str(out), "--data", str(data), "--duration", "2",
                 "--only", "synthetic-standing", "quiet", "--methods", "cps",
                 "--no-plots", "--quiet"])
    assert code == 0
    document = json.loads((out / "results.json").read_text())
    assert document["avatar"]["height_m"] == "measured"
    text = (out / "report.md").read_text()
    for experiment in document["experiments"]:
        body = experiment["body"]
        # both are the 1.75 m synthetic actor, whose pelvis is at PELVIS_FRACTION
        expected = PELVIS_FRACTION * 1.75 / standing_waist_fraction()
        assert body["height_m"] == pytest.approx(expected, rel=0.015)
        assert body["torso_length_m"] > 0.6
        # the arms that reach this actor's hands from where the body carries its shoulders
        assert 0.5 < body["arm_length_m"] < 0.8 and 0.25 < body["shoulder_width_m"] < 0.45
        assert f"| {experiment['name']} | {experiment['kind']} | " in text
        assert f" | {body['height_m']:.2f} | cps |" in text


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--height", "3"], "footfall eval: error: argument --height: expected a height in m"),
        (["--data", "nowhere"], "footfall eval: --data: no such folder nowhere"),
        (["--only", "moon-walk"], "footfall eval: --only: unknown experiment moon-walk"),
        (["--duration", "0.1"], "footfall eval: --duration: expected a length in [1, 600] s"),
        (["--seeds", "0"], "footfall eval: --seeds: expected a count in [1, 100]"),
    ],
)
def test_bad_arguments_exit_2(tmp_path, capsys, arguments, message):
    try:
        code = main(["eval", "--out", str(tmp_path / "o"), *arguments])
    except SystemExit as error:  # argparse's own errors
        code = error.code
    assert code == 2
    assert message in capsys.readouterr().err


def test_experiments_cover_the_paper():
    papers = {experiment.paper for experiment in synthetic_experiments()}
    assert {"5.1 ideal double loop", "5.3 height variation"} <= papers


def test_clips_are_classified_from_their_sidecar(tmp_path):
    for name, info in (("walk", {"kind": "a: walking", "steps_total": 9}),
                       ("figure8_walk", {"kind": "a: figure-eight walk", "steps_total": 16}),
                       ("stand", {"kind": "b: standing", "steps_total": 0})):
        (tmp_path / f"{name}.csv").write_text("t\n")
        (tmp_path / f"{name}.json").write_text(json.dumps(info))
    kinds = {e.name: (e.kind, e.paper) for e in clip_experiments(tmp_path)}
    assert kinds == {
        "figure8_walk": ("walking", "5.1 motion-capture double loop"),
        "stand": ("standing", "5.2 motion-capture standing"),
        "walk": ("walking", ""),
    }


def test_target_checks_and_report():
    walking = {"contact_stability": 0.96, "foot_skating_m": 0.0, "step_count_ratio": 1.4,
               "spurious_steps_per_17s": None, "standing_s": 0.0}
    assert target_checks("walking", walking) == [
        ("stability >= 0.95", True), ("skating <= 5 mm", True), ("steps 0.8-1.25x truth", False)
    ]
    standing = {"contact_stability": 0.97, "foot_skating_m": 0.0,
                "spurious_steps_per_17s": 0.5, "standing_s": 20.0}
    assert target_checks("standing", standing)[:2] == [
        ("stability >= 0.98", False), ("<= 1 step / 17 s standing", True)
    ]
    rows = [{"name": "a", "kind": "standing", "paper": "", "runs": {
        "cps": standing, "capture-point": {"contact_stability": 0.5}}}]
    text = report(rows, ["cps", "capture-point"])
    assert "| a | cps beats the baselines | yes |" in text
    assert "| a | stability >= 0.98 | **no** |" in text
    # a target above the ceiling of the run's timing says so
    capped = {**standing, "contact_stability_ceiling": 0.9, "truth_contact_stability_ceiling": 0.8}
    rows[0]["runs"]["cps"] = capped
    text = report(rows, ["cps", "capture-point"])
    assert ("| a | stability >= 0.98 | **no** (ceiling 0.900 with this timing, 0.800 with the "
            "recorded feet's) |") in text
    assert "| a | standing | – | – | cps | 0.970 | 0.900 | 0.800 |" in text  # no body: no height
    rows[0]["runs"]["cps"] = {**standing, "contact_stability_ceiling": 0.99}
    assert "| a | stability >= 0.98 | **no** |" in report(rows, ["cps", "capture-point"])


def test_running_fraction():
    times = np.arange(10) * 0.5
    inside = np.array([1, 1, 0, 0, 1, 1, 1, 1, 0, 1], dtype=bool)
    fraction = running_fraction(inside, times, window_s=1.0)
    assert fraction[0] == 1.0
    assert fraction[3] == pytest.approx(1 / 3)


def test_eval_seeds_reports_the_spread_of_synthetic_runs(tmp_path, capsys):
    data = _quiet_clip(tmp_path)
    out = tmp_path / "eval"
    code = main(["eval", "--out", str(out), "--data", str(data), "--duration", "3",
                 "--only", "ideal-double-loop", "quiet", "--methods", "cps", "--seeds", "3",
                 "--no-plots"])
    assert code == 0
    document = json.loads((out / "results.json").read_text())
    loop, clip = document["experiments"]
    assert "seeds" not in clip  # a recording has no seed
    spread = loop["seeds"]["cps"]
    values = spread["contact_stability"]
    assert len(values) == 3
    assert values[0] == loop["runs"]["cps"]["contact_stability"]
    # each seed is its own run of the same pipeline (checked against a direct run)
    from footfall.client.avatar import AvatarConfig
    from footfall.evaluation.reconstruct import reconstruct

    frames = load_recording("synthetic:figure8?duration=3", seed=2).frames()
    assert values[2] == pytest.approx(
        reconstruct(frames, AvatarConfig(method="cps")).metrics["contact_stability"]
    )
    assert spread["mean"] == pytest.approx(sum(values) / 3)
    assert spread["min"] == min(values) and spread["max"] == max(values)
    text = (out / "report.md").read_text()
    assert "## Seed spread of contact stability (synthetic experiments)" in text
    assert "| ideal-double-loop | cps | 3 |" in text
    assert "[3/4] ideal-double-loop cps seed 2 [" in capsys.readouterr().err


def test_eval_runs_the_papers_configuration_on_request(tmp_path, capsys):
    out = tmp_path / "eval"
    code = main(["eval", "--out", str(out), "--duration", "8", "--only", "ideal-double-loop",
                 "--methods", "cps", "--no-plots", "--quiet",
                 "--landing-rule", "plan", "--standing-com", "waist", "--height", "1.75"])
    assert code == 0
    document = json.loads((out / "results.json").read_text())
    assert document["avatar"] == {"height_m": 1.75, "profile": None, "calibrate": "auto",
                                  "landing_rule": "plan", "standing_com": "waist"}
    run = document["experiments"][0]["runs"]["cps"]
    from footfall.client.avatar import AvatarConfig
    from footfall.evaluation.reconstruct import reconstruct

    frames = load_recording("synthetic:figure8?duration=8").frames()
    paper = reconstruct(frames, AvatarConfig(landing_rule="plan", standing_com="waist"))
    assert run["contact_stability"] == pytest.approx(paper.metrics["contact_stability"])
    assert run["step_duration_mean_s"] == pytest.approx(paper.metrics["step_duration_mean_s"])
    default = reconstruct(frames, AvatarConfig())
    assert run["step_duration_mean_s"] != pytest.approx(default.metrics["step_duration_mean_s"])
    text = (out / "report.md").read_text()
    assert "landing rule `plan` and standing test `waist`" in text
    with pytest.raises(SystemExit):
        main(["eval", "--out", str(out), "--standing-com", "knees"])
    assert "invalid choice: 'knees'" in capsys.readouterr().err


def test_seed_spread_skips_undefined_values():
    figures = seed_spread([0.5, None, 0.7])
    assert figures["mean"] == pytest.approx(0.6)
    assert figures["min"] == 0.5 and figures["max"] == 0.7
    assert seed_spread([None])["mean"] is None


def test_eval_scores_likeness_to_recorded_feet_for_every_method(tmp_path, capsys):
    """A walking clip with recorded feet: every likeness figure, per method, in every output."""
    data = tmp_path / "data"
    data.mkdir()
    recording = load_recording("synthetic:figure8?duration=6")
    write_tracking_csv(data / "walk.csv", recording.times, recording.positions,
                       recording.orientations, recording.truth)
    out = tmp_path / "eval"
    code = main(["eval", "--out", str(out), "--data", str(data), "--only", "walk",
                 "--quiet", "--markdown"])
    assert code == 0
    (walk,) = json.loads((out / "results.json").read_text())["experiments"]
    likeness = ("phase_agreement", "timing_error_mean_s", "timing_error_signed_mean_s",
                "landing_error_mean_m", "foot_position_error_mean_m", "cadence_ratio",
                "matched_fraction", "whole_body_balance", "truth_contact_stability")
    for method, metrics in walk["runs"].items():
        for key in likeness:
            assert isinstance(metrics[key], float), (method, key)
        assert 0.0 <= metrics["phase_agreement"] <= 1.0
    report_text = (out / "report.md").read_text()
    assert "## Likeness to the recorded feet" in report_text
    assert "| walk | procedural |" in report_text
    printed = capsys.readouterr().out
    assert printed.startswith("| clip | kind | phase agreement |")
    assert "| walk | walking |" in printed
    assert "Mean over the 1 walking clips with recorded feet:" in printed
    for method in ("cps", "cps-fixed", "capture-point", "procedural"):
        assert f"| {method} |" in printed
    for name in ("walk_footsteps.png", "likeness.png"):
        assert (out / name).stat().st_size > 1000


def test_an_unreadable_clip_is_reported_and_skipped_the_rest_evaluated(tmp_path, capsys):
    data = _quiet_clip(tmp_path)
    (data / "broken.csv").write_text("t,head_x\n0.0,zero\n")
    out = tmp_path / "eval"
    code = main(["eval", "--out", str(out), "--data", str(data), "--methods", "cps",
                 "--only", "broken", "quiet", "--no-plots", "--quiet"])
    assert code == 1
    document = json.loads((out / "results.json").read_text())
    assert [experiment["name"] for experiment in document["experiments"]] == ["quiet"]
    assert [entry["name"] for entry in document["skipped"]] == ["broken"]
    error = capsys.readouterr().err
    assert "footfall eval: skipping broken: " in error
    assert "1 of 2 recordings skipped (broken)" in error
    assert "## Skipped recordings" in (out / "report.md").read_text()
    # a bad profile is refused before anything runs
    (tmp_path / "p.json").write_text("[]")
    assert main(["eval", "--out", str(out), "--profile", str(tmp_path / "p.json")]) == 2
    assert "not a footfall profile" in capsys.readouterr().err
