"""The picture of plane-set detections: each detection's planes outlined in its class's
colour, the floor tinted, and a label naming the class, the score and the rule that
fired, drawn on the camera image (shaded depth where the cloud has no colours)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from objcat.cloud import Cloud
from objcat.scene.detect import PlaneDetections
from objcat.scene.render import (
    CLASS_COLOURS,
    SUPPORT_TINTS,
    _background,
    _mask,
    _outline,
    _pixel_grid,
    draw_labels,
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
    return draw_labels(image, labels)
