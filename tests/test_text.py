import numpy as np
import pytest

from footfall.viewer.text import WHITE_PATCH_PX, TextAtlas


def test_strings_are_rasterized_once_and_cached():
    atlas = TextAtlas(font_size_px=14, width_px=256, height_px=128)
    first = atlas.entry("alice")
    assert atlas.rasterized == 1
    assert atlas.entry("alice") is first
    assert atlas.rasterized == 1
    atlas.entry("bob")
    assert atlas.rasterized == 2 and len(atlas) == 2
    u0, v0, u1, v1 = first.uv
    x0, y0 = round(u0 * 256), round(v0 * 128)
    patch = atlas.image[y0 : y0 + first.height_px, x0 : x0 + first.width_px]
    assert patch.shape == (first.height_px, first.width_px, 2)
    assert patch[..., 0].max() == 255  # glyphs drawn in the rectangle
    assert np.array_equal(patch[1:, 1:, 1], patch[:-1, :-1, 0])  # the shadow, one pixel off
    assert u1 > u0 and v1 > v0


def test_white_patch_and_dirty_rows():
    atlas = TextAtlas(width_px=128, height_px=64)
    assert atlas.take_dirty_rows() == (0, 64)  # fresh atlas: everything to upload
    assert atlas.take_dirty_rows() is None
    assert (atlas.image[:WHITE_PATCH_PX, :WHITE_PATCH_PX] == 255).all()
    u, v, _, _ = atlas.white_uv
    assert (atlas.image[int(v * 64), int(u * 128)] == 255).all()
    entry = atlas.entry("x")
    first, end = atlas.take_dirty_rows()
    assert first <= entry.uv[1] * 64 and end >= entry.uv[3] * 64


def test_a_full_atlas_is_cleared_and_refilled():
    atlas = TextAtlas(font_size_px=12, width_px=64, height_px=64)
    generation = atlas.generation
    for k in range(40):
        atlas.entry(f"label {k}")
    assert atlas.generation > generation
    assert len(atlas) < 40
    entry = atlas.entry("label 39")
    assert 0.0 <= entry.uv[1] < entry.uv[3] <= 1.0


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"font_size_px": 4}, r"^font_size_px: expected >= 6, got 4$"),
        ({"width_px": 32}, r"^width_px, height_px: expected >= 64, got 32, 1024$"),
    ],
)
def test_atlas_validates(arguments, message):
    with pytest.raises(ValueError, match=message):
        TextAtlas(**arguments)


def test_long_strings_are_clipped_to_the_atlas_width():
    atlas = TextAtlas(width_px=64, height_px=64)
    entry = atlas.entry("a very long label that cannot fit")
    assert entry.width_px <= 62
    assert np.isfinite(entry.uv).all()
