"""The annotated picture of a frame: support planes tinted, each candidate outlined in a
colour of its own (two boxes stacked or touching stay apart) and named.

Drawn on the camera image itself (the cloud's colours, or shaded depth without them) so
that a reader sees what the robot saw; organized clouds map pixel for pixel, unorganized
ones with intrinsics are projected. Rejected clusters get a thin grey outline, so a
missing object can be told apart from a filtered one.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from matplotlib import font_manager
from PIL import Image, ImageDraw, ImageFont
from scipy import ndimage

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_bytes
from objcat.scene.pipeline import SceneResult

SUPPORT_TINTS = [(40, 110, 255), (0, 200, 160), (250, 170, 0), (190, 80, 255)]
CANDIDATE_COLOURS = [(230, 25, 75), (60, 180, 75), (255, 225, 25), (245, 130, 48),
                     (145, 30, 180), (70, 240, 240), (240, 50, 230), (210, 245, 60),
                     (0, 130, 200), (250, 190, 212), (170, 110, 40), (255, 250, 200)]
CLASS_COLOURS = CANDIDATE_COLOURS  # the same palette where a picture colours by class


def _pixel_grid(cloud: Cloud) -> tuple[tuple[int, int], np.ndarray]:
    """Image size and, per flat point index, its flat pixel index (-1: off the image)."""
    if cloud.is_organized:
        h, w = cloud.shape
        return (h, w), np.arange(h * w)
    if cloud.intrinsics is None:
        raise InputError("cloud", "a picture needs an organized cloud or camera intrinsics")
    k = cloud.intrinsics
    u, v = k.project(cloud.flat())
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(u) & np.isfinite(v) & (u >= -0.5) & (v >= -0.5) & (
            u < k.width - 0.5) & (v < k.height - 0.5)
    pixel = np.full(cloud.size, -1, dtype=np.int64)
    pixel[ok] = np.rint(v[ok]).astype(np.int64) * k.width + np.rint(u[ok]).astype(np.int64)
    return (k.height, k.width), pixel


def _background(cloud: Cloud, shape: tuple[int, int], pixel: np.ndarray) -> np.ndarray:
    h, w = shape
    image = np.zeros((h * w, 3), dtype=np.uint8)
    ok = pixel >= 0
    if cloud.colors is not None:
        colours = cloud.colors.reshape(-1, 3).copy()
        invalid = ~cloud.valid.reshape(-1)
        colours[invalid] = colours[invalid] // 3  # no depth there: dimmed
        image[pixel[ok]] = colours[ok]
        return image.reshape(h, w, 3)
    z = cloud.flat()[:, 2]
    good = ok & np.isfinite(z)
    if good.any():
        lo, hi = np.percentile(z[good], [1, 99])
        shade = 230 - 180 * np.clip((z[good] - lo) / max(hi - lo, 1e-6), 0, 1)
        image[pixel[good]] = shade.astype(np.uint8)[:, None]
    return image.reshape(h, w, 3)


def _mask(shape: tuple[int, int], pixel: np.ndarray, indices: np.ndarray,
          close: bool) -> np.ndarray:
    """Image mask of some points; ``close`` fills the gaps between projected points."""
    mask = np.zeros(shape[0] * shape[1], dtype=bool)
    px = pixel[indices]
    mask[px[px >= 0]] = True
    mask = mask.reshape(shape)
    return ndimage.binary_closing(mask, iterations=2) if close else mask


def _font(size: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)
    except OSError:
        return ImageFont.load_default()


def render_scene(cloud: Cloud, result: SceneResult, tint: float = 0.4) -> np.ndarray:
    """(H, W, 3) uint8 picture of ``result`` drawn over the frame ``cloud``."""
    shape, pixel = _pixel_grid(cloud)
    close = not cloud.is_organized
    image = _background(cloud, shape, pixel).astype(np.float32)
    for i, plane in enumerate(result.supports):
        mask = _mask(shape, pixel, plane.indices, close)
        colour = np.array(SUPPORT_TINTS[i % len(SUPPORT_TINTS)], dtype=np.float32)
        image[mask] = (1 - tint) * image[mask] + tint * colour
    image = image.astype(np.uint8)
    for cand, _ in result.rejected:
        edge = _outline(_mask(shape, pixel, cand.indices, close), 1)
        image[edge] = (150, 150, 150)
    boxes = []
    for number, det in enumerate(result.detections):  # each candidate its own colour
        mask = _mask(shape, pixel, det.candidate.indices, close)
        colour = CANDIDATE_COLOURS[number % len(CANDIDATE_COLOURS)]
        grown = ndimage.binary_dilation(mask, iterations=1)
        image[_outline(grown, 1)] = (0, 0, 0)  # a dark rim keeps the outline visible
        image[_outline(mask, 2)] = colour
        rows, cols = np.nonzero(mask)
        if len(rows):
            boxes.append((f"{det.label} {det.score:.2f}", colour, int(cols.min()),
                          int(rows.min())))
    return draw_labels(image, boxes)


def draw_labels(image: np.ndarray, labels: list[tuple[str, tuple[int, int, int], int, int]]
                ) -> np.ndarray:
    """``image`` with each ``(text, colour, x, y)`` label drawn above its object's top-left
    corner on a black box, moved down past the labels already drawn so none hides another."""
    shape = image.shape[:2]
    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    font = _font(max(11, shape[0] // 36))
    placed: list[tuple[int, int, int, int]] = []
    for text, colour, x, y in labels:
        left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
        w, h = right - left + 6, bottom - top + 5
        x0, y0 = min(x, shape[1] - w), max(0, y - h - 1)
        while any(x0 < bx + bw and bx < x0 + w and y0 < by + bh and by < y0 + h
                  for bx, by, bw, bh in placed) and y0 + h < shape[0]:
            y0 += h
        placed.append((x0, y0, w, h))
        draw.rectangle([x0, y0, x0 + w, y0 + h], fill=(0, 0, 0))
        draw.text((x0 + 3 - left, y0 + 2 - top), text, fill=colour, font=font)
    return np.asarray(picture)


def _outline(mask: np.ndarray, width: int) -> np.ndarray:
    """The mask's outer edge, ``width`` pixels wide (holes filled: points the outlier
    filter dropped inside an object would draw rings of their own)."""
    solid = ndimage.binary_fill_holes(mask)
    return solid & ~ndimage.binary_erosion(solid, iterations=width, border_value=0)


def save_png(image: np.ndarray, path: str | Path) -> None:
    """Write an RGB array as PNG, atomically."""
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG", optimize=True)
    atomic_write_bytes(path, buffer.getvalue())
