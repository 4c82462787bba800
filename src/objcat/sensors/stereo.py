"""Dense stereo: a rectified left/right image pair to a disparity map (OpenCV's semi-global
matcher, Hirschmueller, "Stereo processing by semiglobal matching and mutual
information", PAMI 2008) and then to an organized cloud in the left camera's optical frame
(x right, y down, z forward): z = f b / d.

The calibration is the rectified pair's: focal length and principal point of the left
camera (pixels) and the baseline (metres, right camera at +x), in a JSON file
``{"width", "height", "fx", "fy", "cx", "cy", "baseline"}``. Depths outside the stereo
preset's working range (:data:`objcat.sensors.presets.SENSORS` ``["stereo"]``) are dropped,
as the sensor's own pipeline would. :func:`render_stereo_pair` renders a textured pair of a
simulated scene through the ray caster, so the matcher and the stereo noise model can be
checked against ground truth.

``cv2`` is imported inside the functions that use it.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from objcat.camera import Intrinsics
from objcat.cloud import Cloud
from objcat.errors import InputError
from objcat.io.bags import BagFrames


@dataclass(frozen=True)
class StereoCalibration:
    """A rectified stereo pair: the left camera and the baseline to the right one."""

    intrinsics: Intrinsics
    baseline: float

    def __post_init__(self) -> None:
        if not self.baseline > 0:
            raise InputError("calibration", f"baseline must be > 0 m, got {self.baseline}")

    @property
    def focal_baseline(self) -> float:
        """f b in pixel-metres: depth = f b / disparity."""
        return self.intrinsics.fx * self.baseline

    def to_json(self) -> str:
        return json.dumps({**asdict(self.intrinsics), "baseline": self.baseline}, indent=2)

    @classmethod
    def from_json_file(cls, path: str | os.PathLike[str]) -> StereoCalibration:
        try:
            data = json.loads(Path(path).read_text())
            camera = Intrinsics(int(data["width"]), int(data["height"]), float(data["fx"]),
                                float(data.get("fy", data["fx"])), float(data["cx"]),
                                float(data["cy"]))
            return cls(camera, float(data["baseline"]))
        except FileNotFoundError:
            raise InputError(path, "no such file") from None
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise InputError(path, f"not a stereo calibration JSON file: needs width, "
                             f"height, fx, cx, cy, baseline ({exc})") from None
        except InputError as exc:
            raise InputError(path, exc.problem) from None


@dataclass(frozen=True)
class MatcherParams:
    """OpenCV StereoSGBM settings. ``num_disparities`` (a multiple of 16) bounds the near
    range: z_min = f b / num_disparities (0.48 m for the Bumblebee2 preset at 128 px).
    P1/P2 are the smoothness penalties OpenCV's documentation recommends (8 and 32 times
    channels x block_size^2)."""

    num_disparities: int = 128
    block_size: int = 5
    uniqueness_ratio: int = 10
    speckle_window: int = 100
    speckle_range: int = 2
    max_lr_difference: int = 1

    def __post_init__(self) -> None:
        if self.num_disparities < 16 or self.num_disparities % 16:
            raise InputError("--num-disparities", f"must be a positive multiple of 16, got "
                             f"{self.num_disparities}")
        if self.block_size < 1 or self.block_size % 2 == 0:
            raise InputError("--block-size", f"must be odd and >= 1, got {self.block_size}")


def to_grey(image: np.ndarray) -> np.ndarray:
    """uint8 grey image from grey or RGB input."""
    image = np.asarray(image)
    if image.ndim == 3:
        weights = np.array([0.299, 0.587, 0.114])
        image = image[..., :3].astype(np.float64) @ weights
    if image.dtype != np.uint8:
        image = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(image)


def sgbm_disparity(left: np.ndarray, right: np.ndarray,
                   params: MatcherParams = MatcherParams()) -> np.ndarray:
    """Disparity in pixels of each left pixel (float32, NaN where matching failed)."""
    import cv2

    left, right = to_grey(left), to_grey(right)
    if left.shape != right.shape:
        raise InputError("stereo", f"left image is {left.shape[::-1]} but right is "
                         f"{right.shape[::-1]}")
    area = params.block_size ** 2
    matcher = cv2.StereoSGBM_create(
        minDisparity=0, numDisparities=params.num_disparities, blockSize=params.block_size,
        P1=8 * area, P2=32 * area, disp12MaxDiff=params.max_lr_difference,
        uniquenessRatio=params.uniqueness_ratio, speckleWindowSize=params.speckle_window,
        speckleRange=params.speckle_range, mode=cv2.STEREO_SGBM_MODE_SGBM)
    fixed = matcher.compute(left, right)  # int16, disparity * 16
    disparity = fixed.astype(np.float32) / np.float32(16.0)
    disparity[fixed <= 0] = np.nan
    return disparity


def disparity_to_depth(disparity: np.ndarray, calibration: StereoCalibration,
                       min_range: float = 0.0, max_range: float = np.inf) -> np.ndarray:
    """z = f b / d (metres, NaN where no disparity or outside [min_range, max_range])."""
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = np.float32(calibration.focal_baseline) / disparity
    depth[~((depth >= min_range) & (depth <= max_range))] = np.nan
    return depth


def stereo_cloud(left: np.ndarray, right: np.ndarray, calibration: StereoCalibration,
                 params: MatcherParams = MatcherParams(), sensor: str = "stereo") -> Cloud:
    """The organized cloud of a rectified pair in the left camera's frame; a colour left
    image gives the colours. Depth is limited to the ``sensor`` preset's range."""
    from objcat.sensors.presets import get_sensor

    camera = calibration.intrinsics
    if np.asarray(left).shape[:2] != (camera.height, camera.width):
        raise InputError("stereo", f"images are {left.shape[1]} x {left.shape[0]} but the "
                         f"calibration is {camera.width} x {camera.height}")
    preset = get_sensor(sensor)
    depth = disparity_to_depth(sgbm_disparity(left, right, params), calibration,
                               preset.min_range, preset.max_range)
    colors = np.asarray(left)[..., :3] if np.asarray(left).ndim == 3 else None
    return Cloud(points=camera.backproject(np.nan_to_num(depth, nan=0.0)), colors=colors,
                 intrinsics=camera)


def read_image(path: str | os.PathLike[str]) -> np.ndarray:
    """An 8-bit grey or RGB image file as an array."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as image:
            if image.mode not in ("L", "RGB"):
                image = image.convert("RGB")
            return np.asarray(image)
    except FileNotFoundError:
        raise InputError(path, "no such file") from None
    except (UnidentifiedImageError, OSError, SyntaxError) as exc:
        raise InputError(path, f"not a readable image ({exc})") from None


# ------------------------------------------------------------------ simulated pairs
def value_noise(points: np.ndarray, cell: float, table: np.ndarray) -> np.ndarray:
    """Trilinear value noise in [0, 1) of world points on a lattice of ``cell`` metres:
    a texture that sticks to the surfaces, so both cameras see the same pattern."""
    p = points / cell
    base = np.floor(p)
    frac = p - base
    base = base.astype(np.int64)
    out = np.zeros(len(points))
    for corner in range(8):
        offset = np.array([(corner >> k) & 1 for k in range(3)])
        ijk = base + offset
        key = (ijk[:, 0] * 73856093) ^ (ijk[:, 1] * 19349663) ^ (ijk[:, 2] * 83492791)
        weight = np.prod(np.where(offset, frac, 1.0 - frac), axis=1)
        out += weight * table[key % len(table)]
    return out


def surface_texture(points: np.ndarray, seed: int) -> np.ndarray:
    """Grey values (0-255) of world points: three octaves of value noise (4 mm, 1.6 cm,
    6.4 cm), like the speckled, mottled surfaces of a textured scene."""
    table = np.random.default_rng(seed).random(1 << 20)
    grey = np.zeros(len(points))
    for cell, weight in ((0.004, 0.5), (0.016, 0.3), (0.064, 0.2)):
        grey += weight * value_noise(points, cell, table)
    return grey * 255.0


def render_stereo_pair(meshes, calibration: StereoCalibration, pose: np.ndarray,
                       seed: int = 0, supersample: int = 2
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Left and right uint8 images of world meshes seen by a rectified pair whose left
    camera is at ``pose`` (sensor-to-world) and right camera ``baseline`` to its +x, and
    the left camera's exact depth (NaN where no surface). Each pixel averages
    ``supersample``^2 rays (anti-aliasing); surfaces carry :func:`surface_texture`, the
    background is black (nothing to match)."""
    from objcat.sensors.simulator import render

    fine = calibration.intrinsics.scaled(supersample)
    right_pose = np.asarray(pose, dtype=float) @ _translation(calibration.baseline)
    images = []
    for camera_pose in (pose, right_pose):
        rendering = render(meshes, fine, camera_pose, noise=None)
        points = rendering.cloud.points.reshape(-1, 3).astype(np.float64)
        hit = np.isfinite(points).all(axis=1)
        world = points[hit] @ camera_pose[:3, :3].T + camera_pose[:3, 3]
        grey = np.zeros(len(points))
        grey[hit] = surface_texture(world, seed)
        grey = grey.reshape(fine.height, fine.width)
        h, w = calibration.intrinsics.height, calibration.intrinsics.width
        grey = grey[: h * supersample, : w * supersample].reshape(
            h, supersample, w, supersample).mean(axis=(1, 3))
        images.append(np.clip(np.rint(grey), 0, 255).astype(np.uint8))
    exact = render(meshes, calibration.intrinsics, pose, noise=None).true_depth
    return images[0], images[1], exact


def _translation(x: float) -> np.ndarray:
    matrix = np.eye(4)
    matrix[0, 3] = x
    return matrix


# ------------------------------------------------------------------ folders of pairs
def is_stereo_folder(path: Path) -> bool:
    """``left/NAME.png`` and ``right/NAME.png`` with a ``calib.json``."""
    path = Path(path)
    return path.is_dir() and (path / "left").is_dir() and (path / "right").is_dir() and \
        (path / "calib.json").is_file()


class StereoFolderFrames:
    """The frames of a folder of rectified pairs (``left/``, ``right/``, ``calib.json``),
    matched one pair at a time in file-name order, like a stream of depth frames."""

    def __init__(self, folder: str | os.PathLike[str], every: int = 1,
                 params: MatcherParams = MatcherParams()):
        self.folder = Path(folder)
        self.calibration = StereoCalibration.from_json_file(self.folder / "calib.json")
        self.params = params
        lefts = sorted((self.folder / "left").glob("*.png"))
        missing = [p.name for p in lefts if not (self.folder / "right" / p.name).is_file()]
        if missing:
            raise InputError(self.folder / "right", f"has no image for left "
                             f"{', '.join(missing[:3])}")
        if not lefts:
            raise InputError(self.folder / "left", "holds no PNG images")
        self.pairs = list(enumerate(lefts))[::every]

    def __len__(self) -> int:
        return len(self.pairs)

    def __iter__(self):
        from objcat.io.frames import Frame

        for index, left in self.pairs:
            right = self.folder / "right" / left.name
            cloud = stereo_cloud(read_image(left), read_image(right), self.calibration,
                                 self.params)
            yield Frame(cloud=cloud, name=left.stem, index=index, path=left)


class StereoBagFrames(BagFrames):
    """:class:`objcat.io.bags.BagFrames` that also matches a bag's stereo pairs (left and
    right ``sensor_msgs/Image`` with their CameraInfos, paired by header stamp), one pair
    at a time as a depth stream's frames; every other bag reads as with BagFrames."""

    matches_stereo = True

    def __init__(self, *args, params: MatcherParams = MatcherParams(), **kwargs):
        self.params = params
        super().__init__(*args, **kwargs)

    def _stereo_cloud(self, left: np.ndarray, right: np.ndarray, camera: Intrinsics,
                      baseline: float) -> Cloud:
        return stereo_cloud(left, right, StereoCalibration(camera, baseline), self.params)
