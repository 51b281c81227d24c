"""``footfall viewer`` end to end: bad input, files, and a live server that goes away."""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from network_helpers import Processes, free_base_port, wait_for
from PIL import Image

from footfall.cli import main
from footfall.evaluation.result import save_result
from footfall.server.recording import SceneRecorder
from footfall.viewer.overlays import HUD_WARNING
from footfall.viewer.synthetic import synthetic_scene

SMALL = ["--width", "320", "--height", "180", "--samples", "0"]


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """Three seconds at 30 scenes/s.

    user01 joins at 0.7 s and leaves at 2 s, user02 joins at 1.3 s.
    """
    path = tmp_path_factory.mktemp("viewer_cli") / "crowd.ffrec"
    with SceneRecorder(path) as recorder:
        for k in range(90):
            full = synthetic_scene(3, k / 30.0, k)
            users = (
                ["user00"] + (["user01"] if 20 <= k < 60 else []) + (["user02"] if k >= 40 else [])
            )
            recorder.write(
                replace(
                    full,
                    avatars={u: full.avatars[u] for u in users},
                    skeletons={u: full.skeletons[u] for u in users},
                )
            )
    return path


def disconnected(image: np.ndarray) -> bool:
    hud = image[:40, :320].reshape(-1, 3).astype(int)
    return int((np.abs(hud - np.asarray(HUD_WARNING) * 255).max(axis=1) < 40).sum()) > 20


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["x.ffrec", "--server", "h:1"], "footfall viewer: give either FILE or --server, not both"),
        (
            ["--headless"],
            "footfall viewer: --headless needs an output: --out DIR, --video OUT.mp4 "
            "or --snapshot FILE.png",
        ),
        (
            ["--snapshot", "a.png", "--hide", "legs"],
            "footfall viewer: --hide: unknown overlay 'legs' (choose from grid, "
            "support_polygon, footprints, plan, zmp, com, names, hud)",
        ),
        (["--video", "a.mp4", "--seconds", "1"], None),
        (
            ["--video", "a.mp4"],
            "footfall viewer: a live server needs --frames N or --seconds S with --out or --video",
        ),
        (
            ["--video", "a.avi", "--frames", "1"],
            "footfall viewer: --video: expected a .mp4 file name, got a.avi",
        ),
        (
            ["--video", "a.mp4", "--frames", "1", "--width", "321"],
            "footfall viewer: --video: expected an even --width and --height, got 321x720",
        ),
        (
            ["--snapshot", "a.png", "--frames", "2", "--seconds", "1"],
            "footfall viewer: give either --frames or --seconds, not both",
        ),
        (
            ["--snapshot", "a.png", "--samples", "-1"],
            "footfall viewer: --samples: expected >= 0, got -1",
        ),
        (["nowhere.ffrec", "--snapshot", "a.png"], "footfall viewer: nowhere.ffrec: no such file"),
        (
            ["--snapshot", "a.png", "--fps", "inf"],
            "footfall viewer: fps: expected a finite value > 0, got inf",
        ),
    ],
)
def test_bad_arguments_exit_2_with_a_clear_message(
    arguments, message, capsys, tmp_path, monkeypatch
):
    monkeypatch.chdir(tmp_path)
    if message is None:  # a valid command line for contrast: fails only on the missing server
        arguments = [*arguments, "--wait", "0", "--server", f"127.0.0.1:{free_base_port()}", *SMALL]
        assert main(["viewer", *arguments]) == 1
        return
    assert main(["viewer", *arguments]) == 2
    assert capsys.readouterr().err.strip() == message


def test_a_window_without_display_is_refused(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["viewer"]) == 2
    assert capsys.readouterr().err.strip() == (
        "footfall viewer: no display for a window (DISPLAY is not set); render offscreen with "
        "--snapshot FILE.png, --video OUT.mp4 or --out DIR"
    )
    assert "window" not in " ".join(name for name in sys.modules if name.startswith("viewer."))


def test_a_file_that_is_not_a_recording_exits_2(tmp_path, capsys):
    junk = tmp_path / "junk.ffrec"
    junk.write_bytes(b"\x03abc")
    assert main(["viewer", str(junk), "--snapshot", str(tmp_path / "a.png")]) == 2
    assert "is not a Footfall scene recording" in capsys.readouterr().err


def test_help_explains(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["viewer", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for option in (
        "--server",
        "--headless",
        "--frames",
        "--video",
        "--snapshot",
        "--follow",
        "--hide",
        "--body {mesh,boxes}",
    ):
        assert option in text
    assert "B body (mesh or boxes)" in " ".join(text.split())


def test_body_option_draws_the_mesh_or_the_boxes(recording, tmp_path, capsys):
    images = {}
    for body in ("mesh", "boxes"):
        snapshot = tmp_path / f"{body}.png"
        arguments = [str(recording), "--snapshot", str(snapshot), "--start", "1.5", *SMALL]
        assert main(["viewer", *arguments, "--body", body, "--hide", "names,hud"]) == 0
        images[body] = np.asarray(Image.open(snapshot)).astype(int)
    changed = np.abs(images["mesh"] - images["boxes"]).max(axis=2) > 40
    assert 20 < changed.sum() < 0.2 * changed.size  # the bodies differ, the rest is the same
    with pytest.raises(SystemExit) as exit_info:
        main(["viewer", str(recording), "--snapshot", str(tmp_path / "x.png"), "--body", "skin"])
    assert exit_info.value.code == 2
    assert "invalid choice: 'skin'" in capsys.readouterr().err


def test_snapshots_of_a_recording_and_of_a_result(recording, tmp_path):
    snapshot = tmp_path / "rec.png"
    assert (
        main(["viewer", str(recording), "--snapshot", str(snapshot), "--start", "1.5", *SMALL]) == 0
    )
    assert Image.open(snapshot).size == (320, 180)
    scenes = [synthetic_scene(1, k / 100.0, k) for k in range(20)]
    states = [replace(s.avatars["user00"], tracking_time_s=k / 100.0) for k, s in enumerate(scenes)]
    result = tmp_path / "run.npz"
    save_result(result, scenes[0].skeletons["user00"], states)
    assert (
        main(
            [
                "viewer",
                str(result),
                "--snapshot",
                str(tmp_path / "res.png"),
                "--follow",
                "user00",
                *SMALL,
            ]
        )
        == 0
    )
    assert Image.open(tmp_path / "res.png").size == (320, 180)


def frames_in(folder: Path) -> int:
    return len(list(folder.glob("frame_*.png"))) if folder.is_dir() else 0


def newest_frame(folder: Path) -> np.ndarray | None:
    frames = sorted(folder.glob("frame_*.png"))
    return np.asarray(Image.open(frames[-1])) if frames else None


def test_live_viewer_survives_joins_leaves_and_a_server_that_goes_and_comes_back(
    recording, tmp_path
):
    port = free_base_port()
    replay = ["replay", str(recording), "--port", str(port), "--loop"]
    out = tmp_path / "frames"
    with Processes(tmp_path) as processes:
        server = processes.start(*replay, name="replay")
        viewer = processes.start(
            "viewer",
            "--server",
            f"127.0.0.1:{port}",
            "--headless",
            "--frames",
            "100",
            "--fps",
            "10",
            "--out",
            str(out),
            "--wait",
            "20",
            *SMALL,
            name="viewer",
        )
        wait_for(lambda: frames_in(out) >= 10, 60.0, "ten live frames")
        processes.kill(server)
        gone_at = frames_in(out)
        wait_for(
            lambda: frames_in(out) > gone_at and disconnected(newest_frame(out)),
            30.0,
            "a frame showing the server gone",
        )
        processes.start(*replay, name="replay-again")
        back_at = frames_in(out)
        wait_for(
            lambda: frames_in(out) > back_at and not disconnected(newest_frame(out)),
            40.0,
            "a frame showing the server back",
        )
        wait_for(lambda: viewer.poll() is not None, 60.0, "the viewer to finish its 100 frames")
        assert viewer.returncode == 0, processes.log(viewer)
    assert frames_in(out) == 100
    flags = [disconnected(np.asarray(Image.open(out / f"frame_{k:05d}.png"))) for k in range(100)]
    assert not any(flags[:5]) and any(flags[gone_at : back_at + 1]), flags
    assert not flags[-1], flags  # still connected at the end


def test_curve_flag_matches_the_other_commands_and_keeps_its_old_spelling():
    import argparse

    from footfall.viewer import cli as viewer_cli

    parser = argparse.ArgumentParser()
    viewer_cli.add_arguments(parser)
    assert parser.parse_args(["--curve", "keys"]).curve_dir.name == "keys"
    assert parser.parse_args(["--curve-dir", "old"]).curve_dir.name == "old"
