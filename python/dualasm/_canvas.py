"""A white page to lay rendered panels and a few lines of text out on (Pillow).

The picture files that are mostly rendered images (``assembly.png``, ``keyframes.png``)
need no plotting library: matplotlib spends 0.3-0.5 s a figure resampling and encoding
what Pillow pastes in milliseconds. Sizes are pixels; colours RGB floats in 0..1.
"""

from __future__ import annotations

import functools
import importlib.util
from os import PathLike
from pathlib import Path

import numpy as np


@functools.lru_cache(maxsize=1)
def _font_dir() -> Path | None:
    """matplotlib's bundled DejaVu fonts, found without importing matplotlib."""
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or not spec.submodule_search_locations:
        return None
    folder = Path(next(iter(spec.submodule_search_locations))) / "mpl-data" / "fonts" / "ttf"
    return folder if (folder / "DejaVuSans.ttf").is_file() else None


@functools.lru_cache(maxsize=16)
def font(size: int, bold: bool = False):
    """DejaVu Sans at ``size`` px (the font of the matplotlib pictures), else Pillow's own."""
    from PIL import ImageFont

    folder = _font_dir()
    if folder is not None:
        return ImageFont.truetype(str(folder / f"DejaVuSans{'-Bold' if bold else ''}.ttf"), size)
    return ImageFont.load_default(size)


def _rgb255(color) -> tuple[int, int, int]:
    return tuple(int(round(255 * float(c))) for c in color[:3])


class Page:
    """An RGB page of ``width`` × ``height`` px to paste panels and write text on."""

    def __init__(self, width: int, height: int, background=(1.0, 1.0, 1.0)):
        from PIL import Image, ImageDraw

        self.image = Image.new("RGB", (int(width), int(height)), _rgb255(background))
        self._draw = ImageDraw.Draw(self.image)

    def text(self, x: float, y: float, s: str, *, size: int = 14, color=(0, 0, 0), bold=False,
             anchor: str = "mt") -> None:  # fmt: skip
        """Write ``s`` at (x, y) px; ``anchor`` as in Pillow ("mt": (x, y) is its top middle)."""
        self._draw.text((x, y), s, fill=_rgb255(color), font=font(size, bold), anchor=anchor)

    def panel(self, rgb: np.ndarray, left: int, top: int, title: str = "", *,
              title_size: int = 14, title_color=(0.0, 0.0, 0.0)) -> None:  # fmt: skip
        """Paste an (H, W, 3) uint8 image with its top-left at (left, top) px and a thin grey
        frame, its ``title`` centred just above it."""
        from PIL import Image

        h, w = rgb.shape[:2]
        self.image.paste(Image.fromarray(np.ascontiguousarray(rgb[:, :, :3])), (left, top))
        self._draw.rectangle((left - 1, top - 1, left + w, top + h), outline=(204, 204, 204))
        if title:
            self.text(left + w / 2, top - 8, title, size=title_size, color=title_color,
                      anchor="ms")  # fmt: skip

    def rectangle(self, box, color) -> None:
        """Fill ``box`` (left, top, right, bottom) px with ``color``."""
        self._draw.rectangle(tuple(box), fill=_rgb255(color))

    def line(self, points, color, width: int = 1) -> None:
        """A polyline through ``points`` [(x, y), ...] px."""
        self._draw.line([tuple(p) for p in points], fill=_rgb255(color), width=width)

    def legend(self, entries, center_x: float, y: float, *, size: int = 14) -> None:
        """A row of colour swatches with labels, centred on ``center_x``; ``entries`` are
        (label, RGB) pairs."""
        f = font(size)
        swatch, gap, space = int(1.9 * size), int(0.5 * size), int(2.2 * size)
        widths = [swatch + gap + self._draw.textlength(label, font=f) for label, _ in entries]
        x = center_x - (sum(widths) + space * (len(entries) - 1)) / 2
        for (label, color), w in zip(entries, widths):
            self._draw.rectangle(
                (x, y - size * 0.35, x + swatch, y + size * 0.35), fill=_rgb255(color)
            )
            self.text(x + swatch + gap, y, label, size=size, anchor="lm")
            x += w + space

    def save(self, path: str | PathLike) -> Path:
        """Write the page as PNG (fast zlib level: these files are written on every plan)."""
        p = Path(path)
        self.image.save(p, format="PNG", compress_level=3)
        return p
