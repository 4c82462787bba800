"""Pictures of organized clouds: depth colour map, colour image, label image.

Each picture is an RGB uint8 array with the cloud's H x W; :func:`render` puts several
side by side with a caption above each and :func:`save_png` writes it atomically.
Invalid pixels (NaN points) are black in every picture so that holes look the same.
"""

from __future__ import annotations

import io
import os

import numpy as np

from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.atomic import atomic_write_bytes

MODES = ("depth", "color", "labels")
_GAP, _CAPTION = 8, 16


def depth_picture(cloud: Cloud, colormap: str = "turbo") -> np.ndarray:
    """z as a colour map stretched between the 1st and 99th percentile of valid depth
    (near = blue end), so one far outlier does not flatten the picture."""
    from matplotlib import colormaps

    z = cloud.points[..., 2]
    valid = cloud.valid
    out = np.zeros(cloud.shape + (3,), dtype=np.uint8)
    if valid.any():
        lo, hi = np.percentile(z[valid], [1, 99])
        scaled = np.clip((z[valid] - lo) / max(hi - lo, 1e-9), 0, 1)
        out[valid] = (colormaps[colormap](scaled)[:, :3] * 255).astype(np.uint8)
    return out


def color_picture(cloud: Cloud) -> np.ndarray:
    if cloud.colors is None:
        raise InputError("cloud", "has no colours to draw (try --mode depth)")
    return np.where(cloud.valid[..., None], cloud.colors, 0).astype(np.uint8)


def label_colours(values: np.ndarray) -> np.ndarray:
    """A distinct, stable colour per label value: hues spaced by the golden angle, so
    neighbouring label numbers (the parts of one mOSD object) still differ clearly."""
    from matplotlib.colors import hsv_to_rgb

    values = np.asarray(values, dtype=np.float64)
    hue = (values * 0.618033988749895) % 1.0
    saturation = 0.55 + 0.45 * ((values * 0.37) % 1.0)
    hsv = np.stack([hue, saturation, np.full_like(hue, 0.95)], axis=-1)
    return (hsv_to_rgb(hsv) * 255).astype(np.uint8)


def label_picture(cloud: Cloud) -> np.ndarray:
    if cloud.labels is None:
        raise InputError("cloud", "has no labels to draw (try --mode depth)")
    values, inverse = np.unique(cloud.labels, return_inverse=True)
    palette = label_colours(values)
    palette[values == 0] = 0  # label 0: invalid / unlabelled
    out = palette[inverse.reshape(cloud.shape)]
    out[~cloud.valid] = 0
    return out


_PICTURES = {"depth": depth_picture, "color": color_picture, "labels": label_picture}


def default_modes(cloud: Cloud) -> tuple[str, ...]:
    """Every picture the cloud has data for: depth always, colour and labels when present."""
    present = {"depth": True, "color": cloud.colors is not None,
               "labels": cloud.labels is not None}
    return tuple(m for m in MODES if present[m])


def render(cloud: Cloud, modes: tuple[str, ...] | None = None) -> np.ndarray:
    """The chosen pictures side by side, each captioned, as one RGB array."""
    if not cloud.is_organized:
        raise InputError("cloud", "is not organized (H x W); organize it from intrinsics first")
    if cloud.n_valid == 0:
        raise InputError("cloud", "has no valid points: nothing to draw")
    modes = modes or default_modes(cloud)
    for mode in modes:
        if mode not in _PICTURES:
            raise InputError("mode", f"must be one of {MODES}, got {mode!r}")
    from PIL import Image, ImageDraw, ImageFont  # Pillow: loaded when a picture is drawn

    panels = [_PICTURES[m](cloud) for m in modes]
    h, w = cloud.shape
    canvas = Image.new("RGB", (len(panels) * w + (len(panels) - 1) * _GAP, h + _CAPTION),
                       (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    font = ImageFont.load_default()
    for i, (mode, panel) in enumerate(zip(modes, panels, strict=True)):
        x = i * (w + _GAP)
        canvas.paste(Image.fromarray(panel), (x, _CAPTION))
        draw.text((x + 2, 2), mode, fill=(0, 0, 0), font=font)
    return np.asarray(canvas)


def save_png(picture: np.ndarray, path: str | os.PathLike[str]) -> None:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(picture).save(buffer, format="PNG")
    atomic_write_bytes(path, buffer.getvalue())


def save_figure(fig, path: str | os.PathLike[str]) -> None:
    """A Matplotlib figure as a PNG, written atomically, and the figure closed (a long
    evaluation draws many and pyplot keeps every open one)."""
    from matplotlib import pyplot as plt

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
