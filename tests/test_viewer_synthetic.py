import numpy as np
import pytest

from footfall.viewer.synthetic import (
    SEGMENT_COUNT,
    grid_centres,
    stick_figure_skeleton,
    synthetic_scene,
)


def test_skeleton_is_consistent():
    skeleton = stick_figure_skeleton(1.8, 80.0)
    assert len(skeleton.segment_names) == SEGMENT_COUNT == 19
    assert np.allclose(skeleton.lengths, np.linalg.norm(skeleton.distal_offsets, axis=1))
    assert skeleton.masses.sum() == pytest.approx(80.0)
    assert all(parent < index for index, parent in enumerate(skeleton.parents))


def test_scene_avatars_are_plausible():
    scene = synthetic_scene(4, 1.3, sequence=7)
    assert scene.sequence == 7 and sorted(scene.avatars) == ["user00", "user01", "user02", "user03"]
    for user, avatar in scene.avatars.items():
        skeleton = scene.skeletons[user]
        assert avatar.segment_positions.shape == (19, 3)
        assert np.allclose(np.linalg.norm(avatar.segment_orientations, axis=1), 1.0)
        head_top = avatar.segment_positions[4, 2] + skeleton.distal_offsets[4, 2]
        assert 0.85 * skeleton.height_m < head_top < 1.05 * skeleton.height_m
        polygon = avatar.support_polygon
        x, y = polygon[:, 0], polygon[:, 1]
        assert 0.5 * (x @ np.roll(y, -1) - y @ np.roll(x, -1)) > 0  # counter-clockwise
        assert any(foot.in_contact for foot in avatar.feet)
        assert avatar.plan.swing_foot in ("left", "right")


def test_the_balls_of_the_feet_reach_the_floor_in_stance():
    scene = synthetic_scene(6, 0.9)
    lowest = []
    for user, avatar in scene.avatars.items():
        skeleton = scene.skeletons[user]
        for foot in (13, 17):
            ball = avatar.segment_positions[foot + 1]  # the toes start at the ball
            lowest.append(ball[2] / skeleton.height_m)
    assert min(lowest) == pytest.approx(0.0, abs=0.015)  # the body's bob: 1.2 % of height
    assert max(lowest) < 0.2  # the swing foot's ball stays low


def test_scenes_are_deterministic_and_validated():
    first, second = synthetic_scene(2, 0.5), synthetic_scene(2, 0.5)
    assert np.array_equal(
        first.avatars["user01"].segment_positions, second.avatars["user01"].segment_positions
    )
    assert grid_centres(4).shape == (4, 2)
    with pytest.raises(ValueError, match=r"^avatars: expected >= 0, got -1$"):
        synthetic_scene(-1)
    with pytest.raises(ValueError, match=r"^height_m: expected > 0, got 0.0$"):
        stick_figure_skeleton(0.0)
