"""Pictures of a segmentation in the style of the PLOCRL paper's figures.

The front view is the sensor's image (x right, y down): each region in its own colour with
its number at the centroid, the outline of its convex hull and its normal as an arrow.
Organized clouds are drawn pixel for pixel; unorganized ones are splatted through their
intrinsics, or a virtual pinhole camera at the origin that sees every point.
"""

from __future__ import annotations

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from objcat.camera import Intrinsics  # noqa: E402
from objcat.cloud import Cloud  # noqa: E402
from objcat.io.atomic import atomic_open  # noqa: E402
from objcat.segment.region_growing import Segmentation  # noqa: E402

_GOLDEN = 0.618033988749895


def region_colours(n: int) -> np.ndarray:
    """(n, 3) float RGB, distinct and stable: hues on the golden-ratio sequence."""
    hues = (np.arange(n) * _GOLDEN) % 1.0
    return matplotlib.colors.hsv_to_rgb(np.stack([hues, np.full(n, 0.75),
                                                  np.full(n, 0.95)], axis=1))


def view_camera(cloud: Cloud) -> Intrinsics:
    """The pinhole camera to draw a cloud with: its own, one fitted to the pixel grid of an
    organized cloud, or a 640-pixel-wide virtual camera that sees every point."""
    if cloud.intrinsics is not None:
        return cloud.intrinsics
    pts = cloud.points
    if cloud.is_organized:
        h, w = cloud.shape
        v, u = np.nonzero(cloud.valid & (pts[..., 2] > 0))
        if len(u) >= 2:
            z = pts[v, u, 2]
            fx, cx = np.polyfit(pts[v, u, 0] / z, u, 1)
            fy, cy = np.polyfit(pts[v, u, 1] / z, v, 1)
            if fx > 0 and fy > 0:
                return Intrinsics(w, h, float(fx), float(fy), float(cx), float(cy))
        return Intrinsics(w, h, 525.0 * w / 640, 525.0 * w / 640, (w - 1) / 2, (h - 1) / 2)
    valid = cloud.valid_points()
    valid = valid[valid[:, 2] > 0]
    if len(valid) == 0:
        return Intrinsics(640, 480, 525.0, 525.0, 319.5, 239.5)
    ray_x, ray_y = valid[:, 0] / valid[:, 2], valid[:, 1] / valid[:, 2]
    span = max(float(ray_x.max() - ray_x.min()), float(ray_y.max() - ray_y.min()) * 4 / 3, 1e-6)
    f = 600.0 / span
    return Intrinsics(640, 480, f, f, 320 - f * float(ray_x.min() + ray_x.max()) / 2,
                      240 - f * float(ray_y.min() + ray_y.max()) / 2)


def _label_image(cloud: Cloud, segmentation: Segmentation, camera: Intrinsics
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Region label and RGB background (0-1 floats) per pixel of the view."""
    h, w = camera.height, camera.width
    if cloud.is_organized and cloud.shape == (h, w):
        labels = segmentation.labels
        valid = cloud.valid
        rgb = (cloud.colors / 255.0 if cloud.colors is not None
               else np.repeat(valid[..., None] * 0.8, 3, axis=2))
        return labels, np.where(valid[..., None], rgb, 1.0)
    pts = cloud.flat()
    flat_labels = segmentation.labels.reshape(-1)
    u, v = camera.project(pts)
    with np.errstate(invalid="ignore"):
        inside = (np.isfinite(u) & np.isfinite(v) & (pts[:, 2] > 0) & (u >= -0.5)
                  & (u < w - 0.5) & (v >= -0.5) & (v < h - 0.5))
    ui, vi = np.rint(u[inside]).astype(int), np.rint(v[inside]).astype(int)
    order = np.argsort(-pts[inside, 2])  # far first, so near points win
    labels = np.full((h, w), -1, dtype=np.int32)
    rgb = np.ones((h, w, 3))
    labels[vi[order], ui[order]] = flat_labels[inside][order]
    colours = (cloud.colors.reshape(-1, 3)[inside] / 255.0 if cloud.colors is not None
               else np.full((inside.sum(), 3), 0.8))
    rgb[vi[order], ui[order]] = colours[order]
    return labels, rgb


def render_segmentation(cloud: Cloud, segmentation: Segmentation, path: str | os.PathLike[str],
                        title: str | None = None, arrow_m: float = 0.08) -> None:
    """Write a PNG of the segmentation's front view (atomically).

    Regions are coloured over a faded image of the scene, numbered at their centroids,
    outlined by their convex hulls and marked with their normals (``arrow_m`` metres long).
    """
    camera = view_camera(cloud)
    labels, rgb = _label_image(cloud, segmentation, camera)
    colours = region_colours(len(segmentation.planes))
    grey = rgb.mean(axis=2, keepdims=True)
    image = 0.55 + 0.45 * np.repeat(grey, 3, axis=2)  # faded scene
    assigned = labels >= 0
    if assigned.any():
        image[assigned] = 0.25 * rgb[assigned] + 0.75 * colours[labels[assigned]]
    dpi = 100
    fig = plt.figure(figsize=(camera.width / dpi, camera.height / dpi), dpi=dpi)
    ax = fig.add_axes((0, 0, 1, 1))
    ax.imshow(image, interpolation="nearest")
    ax.set_xlim(-0.5, camera.width - 0.5)
    ax.set_ylim(camera.height - 0.5, -0.5)
    ax.axis("off")
    for plane, colour in zip(segmentation.planes, colours, strict=True):
        outline = plane.centroid + np.vstack([plane.hull, plane.hull[:1]]) @ plane.basis
        hu, hv = camera.project(outline)
        ax.plot(hu, hv, color=0.6 * colour, linewidth=1.2)
        tip = plane.centroid + arrow_m * plane.normal
        (cu, tu), (cv, tv) = camera.project(np.stack([plane.centroid, tip]))
        if np.isfinite([cu, cv, tu, tv]).all():
            ax.annotate("", xy=(tu, tv), xytext=(cu, cv),
                        arrowprops={"arrowstyle": "->", "color": "black", "lw": 1.2})
            ax.text(cu, cv, str(plane.index), fontsize=8, ha="center", va="center",
                    color="black", bbox={"boxstyle": "round,pad=0.15", "fc": "white",
                                         "ec": 0.6 * colour, "alpha": 0.85})
    if title:
        ax.text(6, 14, title, fontsize=9, color="black",
                bbox={"fc": "white", "ec": "none", "alpha": 0.8})
    with atomic_open(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=dpi)
    plt.close(fig)
