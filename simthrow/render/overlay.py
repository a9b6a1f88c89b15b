"""Text drawn over rendered frames: summary lines, a colour legend and a clock, with Pillow and the
DejaVu Sans Mono font that matplotlib ships (MuJoCo's renderer draws no text)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

MAX_TEXT_FRACTION = 0.4
"""The text at the top takes at most this fraction of the frame height; lines beyond are left out."""


def summary_lines(arm: str | None = None, planned_landing=None, simulated_landing=None) -> list[str]:
    """Overlay lines: the arm, the simulated and planned distances from the base (Euclidean norm of
    the landing point [m]) and the simulated-minus-planned error."""
    lines = [f"arm {arm}"] if arm else []
    sim = None if simulated_landing is None else float(np.hypot(*np.asarray(simulated_landing, float)[:2]))
    plan = None if planned_landing is None else float(np.hypot(*np.asarray(planned_landing, float)[:2]))
    if sim is not None:
        lines.append(f"distance {sim:.3f} m")
    if plan is not None:
        lines.append(f"planned  {plan:.3f} m")
    if sim is not None and plan is not None:
        gap = float(np.hypot(*(np.asarray(simulated_landing, float)[:2] - np.asarray(planned_landing, float)[:2])))
        lines.append(f"error {1e3 * (sim - plan):+.2f} mm ({1e3 * gap:.2f} mm apart)")
    return lines


def font_path() -> Path | None:
    """DejaVu Sans Mono in matplotlib's data folder, found without importing matplotlib (which
    would cost a render worker about half a second), or None."""
    spec = importlib.util.find_spec("matplotlib")
    for folder in (spec.submodule_search_locations or []) if spec is not None else []:
        path = Path(folder) / "mpl-data" / "fonts" / "ttf" / "DejaVuSansMono.ttf"
        if path.is_file():
            return path
    return None


def _font(size: int):
    """DejaVu Sans Mono from matplotlib's data (matplotlib is a dependency, Pillow one of its own),
    else Pillow's built-in font."""
    from PIL import ImageFont

    try:
        return ImageFont.truetype(str(font_path()), size)
    except Exception:
        try:
            return ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1 has one fixed-size default font
            return ImageFont.load_default()


class Overlay:
    """Draws the text of a frame with Pillow: white with a black outline, readable on any background.

    The fixed lines (summary, legend) are drawn once into a premultiplied RGBA layer that is blended
    into every frame; only the clock is drawn per frame.
    """

    def __init__(self, width: int, height: int, left: list[str], legend: list[tuple[str, tuple]]):
        self.size = max(9, round(height / 28))
        self.font = _font(self.size)
        self.stroke = max(1, self.size // 10)
        self.line = round(self.size * 1.2)
        self.pad = max(2, self.size // 3)
        self.width, self.height = width, height
        # Layout: the legend beside the summary lines if both fit across, else below them, else
        # left out; never more text rows than fit in MAX_TEXT_FRACTION of the height.
        max_rows = max(0, int((MAX_TEXT_FRACTION * height - 2 * self.pad) // self.line))
        left = list(left)[:max_rows]
        left_width = max((self.font.getlength(s) for s in left), default=0.0)
        legend_width = max((self.font.getlength(s) for s, _ in legend), default=0.0) + self.size + self.pad
        if not legend or left_width + legend_width + 3 * self.pad + 2 * self.stroke <= width:
            self.legend_row = 0
        elif len(left) + len(legend) <= max_rows and legend_width + 2 * self.pad <= width:
            self.legend_row = len(left)
        else:
            legend = []
            self.legend_row = 0
        self.left, self.legend = left, list(legend)
        self._layer: tuple[int, np.ndarray | None, np.ndarray | None] | None = None

    @property
    def rows(self) -> int:
        return max(len(self.left), self.legend_row + len(self.legend))

    @property
    def top_fraction(self) -> float:
        return (2 * self.pad + self.rows * self.line) / self.height if self.rows else 0.0

    @property
    def bottom_fraction(self) -> float:
        return (2 * self.pad + self.line) / self.height

    def _text(self, draw, xy, line: str) -> None:
        draw.text(xy, line, font=self.font, fill=(255, 255, 255, 255), stroke_width=self.stroke,
                  stroke_fill=(0, 0, 0, 255))

    def _fixed_layer(self) -> tuple[int, np.ndarray | None, np.ndarray | None]:
        """(rows, rgb premultiplied (rows, width, 3), alpha (rows, width, 1)) of the fixed text."""
        from PIL import Image, ImageDraw

        rows = min(self.height, round(self.top_fraction * self.height))
        if rows == 0:
            return 0, None, None
        image = Image.new("RGBA", (self.width, rows), (0, 0, 0, 0))
        draw = ImageDraw.Draw(image)
        for i, line in enumerate(self.left):
            self._text(draw, (self.pad, self.pad + i * self.line), line)
        for i, (label, rgba) in enumerate(self.legend, start=self.legend_row):
            y = self.pad + i * self.line
            x = self.width - self.pad - draw.textlength(label, font=self.font) - self.stroke
            self._text(draw, (x, y), label)
            box = self.size * 0.7
            x0, y0 = x - self.pad - box, y + (self.line - box) / 2
            draw.rectangle((x0, y0, x0 + box, y0 + box), fill=tuple(int(255 * c) for c in rgba[:3]) + (255,),
                           outline=(0, 0, 0, 255))
        layer = np.asarray(image, dtype=np.float32)
        return rows, layer[..., :3], layer[..., 3:] / 255.0

    def draw(self, frame: np.ndarray, clock: str) -> np.ndarray:
        from PIL import Image, ImageDraw

        if self._layer is None:
            self._layer = self._fixed_layer()
        rows, rgb, alpha = self._layer
        frame = np.array(frame, copy=True)
        if rows:
            assert rgb is not None and alpha is not None  # drawn whenever there are rows
            top = frame[:rows].astype(np.float32)
            frame[:rows] = np.clip(top * (1.0 - alpha) + rgb, 0, 255).astype(np.uint8)
        image = Image.fromarray(frame)
        self._text(ImageDraw.Draw(image), (self.pad, self.height - self.pad - self.line), clock)
        return np.asarray(image)
