"""Text rasterized once with Pillow into one shared alpha atlas.

Each distinct string is drawn once into a free shelf of a two-channel 8-bit
image (channel 0: glyph coverage, channel 1: the same glyphs one pixel down
and right, a drop shadow that keeps labels legible on any background, drawn
by the same quad); later requests for the same string return the cached rectangle. When
the atlas is full it is cleared and refilled on demand (strings still in use
are rasterized again on their next request). A small white patch at the
atlas origin lets the renderer draw plain rectangles (HUD backgrounds) with
the same program. The renderer uploads the rows that changed.

Units: pixels. Atlas texture coordinates are in [0, 1], v = 0 at the first
image row.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from PIL import Image, ImageDraw, ImageFont

WHITE_PATCH_PX = 4


@dataclass(frozen=True)
class AtlasEntry:
    """Where a string lies in the atlas.

    Attributes:
        uv: ``(u0, v0, u1, v1)`` texture coordinates of the string's rectangle.
        width_px: Width of the rectangle, px.
        height_px: Height of the rectangle, px.
    """

    uv: tuple[float, float, float, float]
    width_px: int
    height_px: int


class TextAtlas:
    """A cache of rasterized strings in one ``(height, width, 2)`` uint8 image.

    Args:
        font_size_px: Font size, px (>= 6).
        width_px: Atlas width, px.
        height_px: Atlas height, px.
    """

    def __init__(self, font_size_px: int = 16, width_px: int = 1024, height_px: int = 1024):
        if font_size_px < 6:
            raise ValueError(f"font_size_px: expected >= 6, got {font_size_px}")
        if width_px < 64 or height_px < 64:
            raise ValueError(f"width_px, height_px: expected >= 64, got {width_px}, {height_px}")
        self.font = ImageFont.load_default(size=font_size_px)
        ascent, descent = self.font.getmetrics()  # type: ignore[union-attr]
        self.line_height_px = int(ascent + descent + 2)
        self.width_px = width_px
        self.height_px = height_px
        self.image = np.zeros((height_px, width_px, 2), np.uint8)
        self.generation = 0
        """Incremented whenever the atlas is cleared."""
        self.rasterized = 0
        """Number of strings rasterized so far (for tests and the benchmark)."""
        self._entries: dict[str, AtlasEntry] = {}
        self._dirty: tuple[int, int] | None = None
        self._clear()

    def _clear(self) -> None:
        self.image[:] = 0
        self.image[:WHITE_PATCH_PX, :WHITE_PATCH_PX] = 255
        self._entries.clear()
        self._shelf_y = 0
        self._shelf_x = WHITE_PATCH_PX + 2
        self._shelf_height = WHITE_PATCH_PX
        self._dirty = (0, self.height_px)
        self.generation += 1

    @property
    def white_uv(self) -> tuple[float, float, float, float]:
        """Texture coordinates inside the white patch (for solid rectangles)."""
        centre_u = 0.5 * WHITE_PATCH_PX / self.width_px
        centre_v = 0.5 * WHITE_PATCH_PX / self.height_px
        return (centre_u, centre_v, centre_u, centre_v)

    def take_dirty_rows(self) -> tuple[int, int] | None:
        """The ``(first, end)`` image rows changed since the last call, or None."""
        dirty, self._dirty = self._dirty, None
        return dirty

    def __len__(self) -> int:
        return len(self._entries)

    def entry(self, text: str) -> AtlasEntry:
        """The atlas rectangle of ``text``, rasterizing it on first use."""
        cached = self._entries.get(text)
        if cached is not None:
            return cached
        width = max(1, int(np.ceil(self.font.getlength(text))) + 3)
        width = min(width, self.width_px - 2)
        height = self.line_height_px + 1
        if self._shelf_x + width > self.width_px:
            self._shelf_y += self._shelf_height + 1
            self._shelf_x = 0
            self._shelf_height = 0
        if self._shelf_y + height > self.height_px:
            self._clear()
            self._shelf_y += self._shelf_height + 1
            self._shelf_x = 0
            self._shelf_height = 0
        x, y = self._shelf_x, self._shelf_y
        picture = Image.new("L", (width, height), 0)
        ImageDraw.Draw(picture).text((1, 1), text, fill=255, font=self.font)
        glyphs = np.asarray(picture)
        self.image[y : y + height, x : x + width, 0] = glyphs
        self.image[y : y + height, x : x + width, 1] = 0
        self.image[y + 1 : y + height, x + 1 : x + width, 1] = glyphs[:-1, :-1]
        self._shelf_x += width + 1
        self._shelf_height = max(self._shelf_height, height)
        first, end = self._dirty if self._dirty is not None else (y, y + height)
        self._dirty = (min(first, y), max(end, y + height))
        self.rasterized += 1
        entry = AtlasEntry(
            (
                x / self.width_px,
                y / self.height_px,
                (x + width) / self.width_px,
                (y + height) / self.height_px,
            ),
            width,
            height,
        )
        self._entries[text] = entry
        return entry
