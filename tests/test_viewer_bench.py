import json

import pytest

from footfall.cli import main


def test_bench_writes_the_frame_rate_as_json(tmp_path, capsys):
    out = tmp_path / "viewer.json"
    arguments = [
        "bench",
        "viewer",
        "--avatars",
        "3",
        "--seconds",
        "0.3",
        "--width",
        "160",
        "--height",
        "96",
    ]
    assert main([*arguments, "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["avatars"] == 3 and result["segments"] == 57
    assert result["fps"] > 0 and result["frames"] >= 1
    assert result["gl_error"] == "GL_NO_ERROR"
    assert result["ground_vertices"] > 0 and result["text_quads"] > 0  # all overlays on
    assert result["first_frame_render_ms"] > 0 and result["first_frame_scene_ms"] > 0
    assert result["first_frame_ms"] == pytest.approx(
        result["first_frame_scene_ms"] + result["first_frame_render_ms"]
    )
    out = capsys.readouterr().out
    assert "3 avatars (57 segments" in out
    assert f"first frame {result['first_frame_ms']:.1f} ms" in out


def test_bench_refuses_bad_numbers(capsys):
    assert main(["bench", "viewer", "--avatars", "-1"]) == 2
    assert (
        capsys.readouterr().err.strip() == "footfall bench viewer: --avatars: expected >= 0, got -1"
    )
    for seconds in ("inf", "nan", "0"):  # inf rendered for ever
        assert main(["bench", "viewer", "--seconds", seconds]) == 2
        assert capsys.readouterr().err.strip() == (
            f"footfall bench viewer: --seconds: expected 0 < seconds <= 3600, got {float(seconds)}"
        )


def test_compare_renders_with_and_without_the_crowd_level_of_detail(tmp_path, capsys):
    out = tmp_path / "viewer.json"
    arguments = ["bench", "viewer", "--avatars", "40", "--seconds", "0.6", "--width", "160",
                 "--height", "96", "--compare", "--json", str(out)]  # fmt: skip
    assert main(arguments) == 0
    compare = json.loads(out.read_text())["compare"]
    assert compare["fps"] > 0 and compare["fps_without_lod"] > 0
    assert compare["ratio"] == compare["fps"] / compare["fps_without_lod"]
    assert "every overlay" in capsys.readouterr().out


def test_compare_body_renders_the_mesh_and_the_boxes_interleaved(tmp_path, capsys):
    out = tmp_path / "viewer.json"
    arguments = ["bench", "viewer", "--avatars", "4", "--seconds", "0.6", "--width", "160",
                 "--height", "96", "--body", "boxes", "--compare-body"]  # fmt: skip
    arguments += ["--json", str(out)]
    assert main(arguments) == 0
    result = json.loads(out.read_text())
    assert result["body"] == "boxes" and "target_fps" not in result  # no goal for 4 avatars
    bodies = result["compare_body"]
    for body in ("mesh", "boxes"):
        assert 0 < bodies[f"{body}_min"] <= bodies[body] <= bodies[f"{body}_max"]
    assert bodies["ratio"] == bodies["mesh"] / bodies["boxes"]
    printed = capsys.readouterr().out
    assert "boxes: capsule segments" in printed and "same run, interleaved: mesh " in printed


def test_the_goal_follows_the_body(monkeypatch, tmp_path):
    from footfall.viewer import bench

    monkeypatch.setattr(bench, "TARGETS_FPS", {"mesh": {2: 1e9}, "boxes": {2: 1.0}})
    for body, met in (("mesh", False), ("boxes", True)):
        out = tmp_path / f"{body}.json"
        arguments = ["bench", "viewer", "--avatars", "2", "--seconds", "0.2", "--width", "64",
                     "--height", "64", "--body", body, "--json", str(out)]  # fmt: skip
        assert main(arguments) == 0
        result = json.loads(out.read_text())
        assert result["meets_target"] is met and result["target_fps"] == (1e9 if not met else 1.0)
