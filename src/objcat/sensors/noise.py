"""Noise models of real depth sensors, applied to the ideal depth image of the ray caster.

A noise model sees what an ideal sensor would see at each pixel (:class:`Surface`) and
returns what the real sensor reports: a depth image with NaN where the sensor gives no
measurement, and the pixel whose surface each pixel actually measured (lateral noise moves
measurements across edges, and the ground truth must move with them).

Three families, one per sensing principle:

- :class:`StructuredLightNoise` (Kinect v1, Xtion): triangulation against a projected
  pattern. Axial noise grows with z^2, lateral jitter at edges, disparity quantised to
  1/8 pixel, no data at grazing angles, shadows where the projector cannot see the point.
- :class:`StereoNoise` (dense correlation stereo): triangulation between two cameras.
  sigma_z = z^2 sigma_d / (f b); holes on untextured surfaces, at grazing angles and where
  the second camera is occluded.
- :class:`TimeOfFlightNoise` (SwissRanger SR-3000): phase measurement of modulated light.
  Range noise inversely proportional to the returned amplitude; flying pixels at depth
  edges; phase wrap-around past the ambiguity range.

Triangulating sensors measure *disparity*; depth noise and quantisation are produced in
disparity space and mapped back (z = f b / d), so the z^2 growth comes out of the geometry
instead of being painted on. Every random draw comes from the ``rng`` the caller passes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from objcat.errors import InputError


@dataclass(frozen=True, eq=False)
class Surface:
    """The ideal measurement at each pixel, in the sensor's optical frame.

    depth:         (H, W) z of the first surface along the pixel's ray, NaN where none.
    range:         (H, W) Euclidean distance from the optical centre to that point.
    cos_incidence: (H, W) |cos| of the angle between the ray and the surface normal.
    shadow:        (H, W) bool, the point is hidden from the emitter (projector or second
                   camera); all False for sensors without one.
    surface_id:    (H, W) int64, one number per (object, part) surface, -1 where none; lets
                   a model give whole surfaces a property (e.g. no texture for stereo).
    """

    depth: np.ndarray
    range: np.ndarray
    cos_incidence: np.ndarray
    shadow: np.ndarray
    surface_id: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        return np.isfinite(self.depth)


@dataclass(frozen=True, eq=False)
class Measurement:
    """What the sensor reports: depth (H, W) with NaN missing, and ``source`` (H, W) int64,
    the flat index of the pixel whose surface each pixel measured (identity without
    lateral noise)."""

    depth: np.ndarray
    source: np.ndarray


def _identity_source(shape: tuple[int, int]) -> np.ndarray:
    return np.arange(shape[0] * shape[1], dtype=np.int64).reshape(shape)


def _check_range(min_range: float, max_range: float) -> None:
    if not 0 <= min_range < max_range:
        raise InputError("noise", f"need 0 <= min_range < max_range, got {min_range}, "
                         f"{max_range}")


def depth_edges(depth: np.ndarray, relative_jump: float = 0.05) -> np.ndarray:
    """Pixels next to a depth discontinuity (a jump larger than ``relative_jump`` * z to a
    4-neighbour, or a neighbour with no surface). Edges are where real sensors misbehave."""
    z = np.where(np.isfinite(depth), depth, np.inf)
    edge = np.zeros(depth.shape, dtype=bool)
    for axis in (0, 1):
        a = np.take(z, np.arange(z.shape[axis] - 1), axis=axis)
        b = np.take(z, np.arange(1, z.shape[axis]), axis=axis)
        with np.errstate(invalid="ignore"):
            jump = np.abs(a - b) > relative_jump * np.minimum(a, b)
        jump &= np.isfinite(np.minimum(a, b))
        lo = [slice(None)] * 2
        hi = [slice(None)] * 2
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        edge[tuple(lo)] |= jump
        edge[tuple(hi)] |= jump
    return edge


def jitter_edges(edges: np.ndarray, sigma_px: np.ndarray, rng: np.random.Generator,
                 width: int = 2) -> np.ndarray:
    """Lateral noise: near depth edges each pixel measures a neighbour's surface, with a
    Gaussian pixel offset of ``sigma_px``. Only near edges, because inside a smooth surface
    a lateral shift would move the point off the surface instead of along it."""
    h, w = edges.shape
    source = _identity_source((h, w))
    from scipy import ndimage  # imported when used: the CLI loads this module to list sensors

    near = ndimage.binary_dilation(edges, iterations=width)
    rows, cols = np.nonzero(near)
    if len(rows) == 0:
        return source
    sigma = sigma_px[rows, cols]
    dv = np.rint(rng.normal(0.0, 1.0, len(rows)) * sigma).astype(np.int64)
    du = np.rint(rng.normal(0.0, 1.0, len(rows)) * sigma).astype(np.int64)
    source[rows, cols] = np.clip(rows + dv, 0, h - 1) * w + np.clip(cols + du, 0, w - 1)
    return source


def disparity_noise(depth: np.ndarray, sigma_z: np.ndarray, focal_baseline: float,
                    step: float, rng: np.random.Generator) -> np.ndarray:
    """Depth measured through a noisy, quantised disparity d = f b / z.

    The Gaussian part is chosen so that the total (Gaussian + quantisation, whose variance
    is step^2 / 12 by Sheppard's correction) has the standard deviation ``sigma_z``: the
    published sigma_z curves were measured on real, already quantised, output.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        d = focal_baseline / depth
        sigma_d = sigma_z * focal_baseline / depth**2
    quantisation_var = step**2 / 12.0 if step > 0 else 0.0
    sigma_g = np.sqrt(np.maximum(sigma_d**2 - quantisation_var, 0.0))
    noisy = d + rng.standard_normal(depth.shape) * np.nan_to_num(sigma_g)
    if step > 0:
        noisy = np.rint(noisy / step) * step
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(noisy > 0, focal_baseline / noisy, np.nan)


def smooth_uniform(shape: tuple[int, int], blob_px: int,
                   rng: np.random.Generator) -> np.ndarray:
    """A spatially smooth random field with values uniform on [0, 1): comparing it with a
    probability p drops a fraction p of pixels in blobs about ``blob_px`` wide, the way
    real sensors lose data in patches rather than as salt-and-pepper noise.

    Bilinear interpolation of a coarse grid of independent standard normals, divided by
    the interpolation's own standard deviation at each pixel, is exactly standard normal
    everywhere; its normal CDF is then exactly uniform."""
    h, w = shape
    coarse = rng.standard_normal((h // blob_px + 2, w // blob_px + 2))
    rows, cols = np.arange(h) / blob_px, np.arange(w) / blob_px
    r0, c0 = rows.astype(np.int64), cols.astype(np.int64)
    wr, wc = (rows - r0)[:, None], (cols - c0)[None, :]
    field = ((1 - wr) * ((1 - wc) * coarse[np.ix_(r0, c0)] + wc * coarse[np.ix_(r0, c0 + 1)])
             + wr * ((1 - wc) * coarse[np.ix_(r0 + 1, c0)] + wc * coarse[np.ix_(r0 + 1, c0 + 1)]))
    std = np.sqrt(((1 - wr) ** 2 + wr**2) * ((1 - wc) ** 2 + wc**2))
    from scipy import special

    return special.ndtr(field / std)


def grazing_dropout(cos_incidence: np.ndarray, start_deg: float, end_deg: float,
                    field: np.ndarray) -> np.ndarray:
    """Pixels lost at grazing incidence: probability 0 below ``start_deg`` rising linearly
    to 1 at ``end_deg`` (the pattern or texture is smeared beyond recognition); ``field``
    (see :func:`smooth_uniform`) makes the losses patchy."""
    angle = np.degrees(np.arccos(np.clip(cos_incidence, 0.0, 1.0)))
    p = np.clip((angle - start_deg) / (end_deg - start_deg), 0.0, 1.0)
    return field < p


@dataclass(frozen=True)
class StructuredLightNoise:
    """Kinect v1 / Xtion (PrimeSense PS1080) structured light.

    Axial noise, Nguyen, Izadi & Lovell, "Modeling Kinect sensor noise for improved 3D
    reconstruction and tracking", 3DIMPVT 2012, eq. (2)-(3) fitted on a Kinect v1:
    ``sigma_z = 0.0012 + 0.0019 (z - 0.4)^2 + 0.0001 / sqrt(z) * theta^2 / (pi/2 - theta)^2``
    (metres, theta the incidence angle) and lateral noise
    ``sigma_L = 0.8 + 0.035 theta / (pi/2 - theta)`` pixels.
    Disparity quantisation, Khoshelham & Elberink, "Accuracy and resolution of Kinect depth
    data for indoor mapping applications", Sensors 12(2), 2012: disparity in 1/8 pixel
    steps with the IR camera's focal length f = 580 px and the projector baseline
    b = 7.5 cm, so the depth step is z^2 / (8 f b) (7 cm at 5 m, as they report).
    The projector sits 7.5 cm to the sensor's right (+x), so shadows fall on the left of
    foreground objects, as in real Kinect frames. Grazing-angle dropout rises from 75 to
    88 deg (Nguyen et al. fit their model up to about 70 deg, beyond which data thin out),
    in patches (:func:`smooth_uniform`); a quarter of the pixels on depth edges are lost.
    """

    min_range: float = 0.5
    max_range: float = 5.0
    baseline: float = 0.075
    focal_px: float = 580.0
    disparity_step: float = 1.0 / 8.0
    axial: tuple[float, float, float] = (0.0012, 0.0019, 0.4)
    axial_angle: float = 0.0001
    lateral_px: tuple[float, float] = (0.8, 0.035)
    grazing_deg: tuple[float, float] = (75.0, 88.0)
    edge_dropout: float = 0.25
    blob_px: int = 6

    def __post_init__(self) -> None:
        _check_range(self.min_range, self.max_range)

    @property
    def emitter_offset(self) -> tuple[float, float, float]:
        return (self.baseline, 0.0, 0.0)

    def _theta_term(self, cos_incidence: np.ndarray) -> np.ndarray:
        theta = np.minimum(np.arccos(np.clip(cos_incidence, 0.0, 1.0)), np.radians(85.0))
        return theta / (np.pi / 2 - theta)

    def depth_sigma(self, surface: Surface) -> np.ndarray:
        """Predicted standard deviation of the measured depth at each pixel (metres)."""
        z = surface.depth
        c0, c1, z0 = self.axial
        t = self._theta_term(surface.cos_incidence)
        with np.errstate(invalid="ignore", divide="ignore"):
            return c0 + c1 * (z - z0) ** 2 + self.axial_angle / np.sqrt(z) * t**2

    def apply(self, surface: Surface, rng: np.random.Generator) -> Measurement:
        lateral = self.lateral_px[0] + self.lateral_px[1] * self._theta_term(
            surface.cos_incidence)
        edges = depth_edges(surface.depth)
        source = jitter_edges(edges, np.nan_to_num(lateral, nan=self.lateral_px[0]), rng)
        seen = Surface(*(a.reshape(-1)[source] for a in (
            surface.depth, surface.range, surface.cos_incidence, surface.shadow,
            surface.surface_id)))
        depth = disparity_noise(seen.depth, self.depth_sigma(seen),
                                self.focal_px * self.baseline, self.disparity_step, rng)
        field = smooth_uniform(depth.shape, self.blob_px, rng)
        lost = seen.shadow | grazing_dropout(seen.cos_incidence, *self.grazing_deg, field)
        lost |= edges & (rng.random(depth.shape) < self.edge_dropout)
        lost |= ~((depth >= self.min_range) & (depth <= self.max_range))
        return Measurement(np.where(lost, np.nan, depth), source)


@dataclass(frozen=True)
class StereoNoise:
    """Dense correlation stereo (e.g. Point Grey Bumblebee2: 12 cm baseline).

    Depth from disparity d = f b / z, so a disparity error sigma_d gives
    ``sigma_z = z^2 sigma_d / (f b)`` (first-order error propagation; e.g. Gallup, Frahm,
    Mordohai & Pollefeys, "Variable baseline/resolution stereo", CVPR 2008, eq. 1).
    sigma_d = 0.2 px is a typical sub-pixel correlation precision for area-based matchers on
    textured surfaces; disparities are output in 1/16 pixel steps (as OpenCV's SGBM does).
    Matching fails on untextured surfaces: each surface is untextured with probability
    ``untextured_fraction`` and then loses the blobs of a smooth random field that fall
    under ``untextured_holes``; textured surfaces lose ``textured_holes`` of their pixels the
    same way. The second camera sits at +x; points it cannot see have no disparity.
    The minimum range follows from the disparity search range (f b / 128 px).
    """

    min_range: float = 0.5
    max_range: float = 6.0
    baseline: float = 0.12
    focal_px: float = 513.5
    sigma_disparity: float = 0.2
    disparity_step: float = 1.0 / 16.0
    grazing_deg: tuple[float, float] = (70.0, 85.0)
    untextured_fraction: float = 0.3
    untextured_holes: float = 0.6
    textured_holes: float = 0.03
    blob_px: int = 12

    def __post_init__(self) -> None:
        _check_range(self.min_range, self.max_range)

    @property
    def emitter_offset(self) -> tuple[float, float, float]:
        return (self.baseline, 0.0, 0.0)

    def depth_sigma(self, surface: Surface) -> np.ndarray:
        return surface.depth**2 * self.sigma_disparity / (self.focal_px * self.baseline)

    def _texture_holes(self, surface: Surface, field: np.ndarray,
                       rng: np.random.Generator) -> np.ndarray:
        ids = np.unique(surface.surface_id[surface.surface_id >= 0])
        untextured_ids = ids[rng.random(len(ids)) < self.untextured_fraction]
        untextured = np.isin(surface.surface_id, untextured_ids)
        return field < np.where(untextured, self.untextured_holes, self.textured_holes)

    def apply(self, surface: Surface, rng: np.random.Generator) -> Measurement:
        depth = disparity_noise(surface.depth, self.depth_sigma(surface),
                                self.focal_px * self.baseline, self.disparity_step, rng)
        field = smooth_uniform(depth.shape, self.blob_px, rng)
        lost = surface.shadow | self._texture_holes(surface, field, rng)
        lost |= grazing_dropout(surface.cos_incidence, *self.grazing_deg, field)
        lost |= ~((depth >= self.min_range) & (depth <= self.max_range))
        return Measurement(np.where(lost, np.nan, depth), _identity_source(depth.shape))


@dataclass(frozen=True)
class TimeOfFlightNoise:
    """MESA SwissRanger SR-3000 continuous-wave time of flight.

    Range precision of a phase-measuring ToF pixel (Lange & Seitz, "Solid-state
    time-of-flight range camera", IEEE J. Quantum Electronics 37(3), 2001, eq. 14):
    ``sigma_r = L / sqrt(8) * sqrt(B) / (2 A)`` with L = c / (2 f_mod) the ambiguity range,
    A the returned amplitude and B the total intensity (signal + background). Amplitude
    falls as cos(theta) / r^2; with the background equal to the signal at 1 m
    (``background``), sigma_r is scaled to ``sigma_1m`` = 5 mm at 1 m on a fronto-parallel
    target: the order of the precision Kahlmann, Remondino & Ingensand ("Calibration for
    increased accuracy of the range imaging camera SwissRanger", ISPRS Commission V
    Symposium 2006) measured with the SR-3000. f_mod = 20 MHz gives L = 7.5 m
    (SR-3000 datasheet); farther surfaces wrap around (r - L) when bright enough.
    Pixels whose amplitude is below ``min_amplitude`` (relative to 1 m fronto-parallel)
    are flagged invalid, as the camera's confidence map does. Pixels on a depth edge see
    both surfaces and report a mixture ("flying pixels"); noise is along the ray.
    """

    min_range: float = 0.3
    max_range: float = 7.5
    sigma_1m: float = 0.005
    background: float = 1.0
    min_amplitude: float = 0.02
    ambiguity_range: float = 7.5
    flying_fraction: float = 0.7

    def __post_init__(self) -> None:
        _check_range(self.min_range, self.max_range)

    emitter_offset = None

    def _amplitude(self, surface: Surface) -> np.ndarray:
        return surface.cos_incidence / np.maximum(surface.range, 1e-6) ** 2

    def range_sigma(self, surface: Surface) -> np.ndarray:
        a = self._amplitude(surface)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.sqrt((a + self.background) / (1.0 + self.background)) / a
        return self.sigma_1m * ratio

    def depth_sigma(self, surface: Surface) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            return self.range_sigma(surface) * surface.depth / surface.range

    def _flying_factor(self, surface: Surface, rng: np.random.Generator) -> np.ndarray:
        """Range factor of flying pixels: edge pixels mix their depth with the farthest 3x3
        neighbour's in random shares (1 elsewhere)."""
        z = surface.depth
        from scipy import ndimage

        far = ndimage.maximum_filter(np.nan_to_num(z, nan=-np.inf), size=3)
        edge = depth_edges(z) & np.isfinite(far) & (rng.random(z.shape) < self.flying_fraction)
        share = rng.random(z.shape)
        return np.where(edge, share * z + (1 - share) * far, z) / z

    def apply(self, surface: Surface, rng: np.random.Generator) -> Measurement:
        r = surface.range * self._flying_factor(surface, rng)
        r = r + rng.standard_normal(r.shape) * np.nan_to_num(self.range_sigma(surface))
        r = np.where(r > self.ambiguity_range, r - self.ambiguity_range, r)
        with np.errstate(invalid="ignore", divide="ignore"):
            depth = r * surface.depth / surface.range
        lost = self._amplitude(surface) < self.min_amplitude
        lost |= ~((depth >= self.min_range) & (depth <= self.max_range))
        return Measurement(np.where(lost, np.nan, depth), _identity_source(depth.shape))


NoiseModel = StructuredLightNoise | StereoNoise | TimeOfFlightNoise
