"""The picture of plane-set detections: each detection's planes outlined in its class's
colour, the floor tinted, and a label naming the class, the score and the rule that
fired, drawn on the camera image (shaded depth where the cloud has no colours)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw
from scipy import ndimage

from objcat.cloud import Cloud
from objcat.scene.detect import PlaneDetections
from objcat.scene.render import (
    CLASS_COLOURS,
    SUPPORT_TINTS,
    _background,
    _font,
    _mask,
    _outline,
    _pixel_grid,
)


def render_detections(cloud: Cloud, result: PlaneDetections, classes: list[str] | None = None,
                      tint: float = 0.35) -> np.ndarray:
    """(H, W, 3) uint8 picture of ``result`` over ``cloud``. ``classes`` fixes the colour
    of each class (default: the detected classes in alphabetical order)."""
    shape, pixel = _pixel_grid(cloud)
    close = not cloud.is_organized
    image = _background(cloud, shape, pixel).astype(np.float32)
    for k in result.floor:
        mask = _mask(shape, pixel, result.planes[k].indices, close)
        image[mask] = (1 - tint) * image[mask] + tint * np.array(SUPPORT_TINTS[0], np.float32)
    image = image.astype(np.uint8)
    classes = classes or sorted({d.cls for d in result.detections})
    labels = []
    for det in result.detections:
        colour = CLASS_COLOURS[classes.index(det.cls) % len(CLASS_COLOURS)
                               if det.cls in classes else 0]
        whole = np.zeros(shape, dtype=bool)
        for k in det.members:  # every plane outlined on its own: the parts that fired
            mask = _mask(shape, pixel, result.planes[k].indices, close)
            image[_outline(ndimage.binary_dilation(mask, iterations=1), 1)] = (0, 0, 0)
            image[_outline(mask, 2)] = colour
            whole |= mask
        rows, cols = np.nonzero(whole)
        if len(rows):
            labels.append((f"{det.cls} {det.score:.2f} (rule {det.rule['rule']})", colour,
                           int(cols.min()), int(rows.min())))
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
            y0 += h  # below the labels already drawn, so none hides another
        placed.append((x0, y0, w, h))
        draw.rectangle([x0, y0, x0 + w, y0 + h], fill=(0, 0, 0))
        draw.text((x0 + 3 - left, y0 + 2 - top), text, fill=colour, font=font)
    return np.asarray(picture)
