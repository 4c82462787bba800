"""Named sensors: the cameras of the two papers and their noise, ready to simulate.

Intrinsics are those of the depth image each sensor delivers (optical frame x right,
y down, z forward). Sources:

- ``kinect``: Microsoft Kinect v1, 640 x 480, fx = fy = 525, principal point at the image
  centre (the default calibration of ROS openni_camera and the TUM RGB-D benchmark);
  usable range 0.5-5 m (Khoshelham & Elberink 2012).
- ``xtion``: ASUS Xtion PRO LIVE, 640 x 480, fx = fy = 570.3 (the PrimeSense default that
  OpenNI reports); datasheet range 0.8-3.5 m; same PS1080 structured light as the Kinect.
- ``stereo``: Point Grey Bumblebee2 BB2-03S2 with 3.8 mm lenses: 640 x 480, 7.4 um pixels
  (f = 3.8 mm / 7.4 um = 513.5 px, 64 deg horizontal field of view), 12 cm baseline.
- ``sr3000``: MESA SwissRanger SR-3000, 176 x 144 pixels, field of view 47.5 x 39.6 deg
  (datasheet), so fx = 88 / tan(23.75 deg) and fy = 72 / tan(19.8 deg) (about 200 px:
  an 8 mm lens on 40 um pixels); range up to the 7.5 m ambiguity distance at 20 MHz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from objcat.camera import Intrinsics
from objcat.errors import InputError, lookup
from objcat.sensors.noise import (
    NoiseModel,
    StereoNoise,
    StructuredLightNoise,
    TimeOfFlightNoise,
)


@dataclass(frozen=True)
class SensorModel:
    """A named depth sensor: its image geometry, working range and noise model."""

    name: str
    intrinsics: Intrinsics
    min_range: float
    max_range: float
    noise: NoiseModel

    def __post_init__(self) -> None:
        if (self.noise.min_range, self.noise.max_range) != (self.min_range, self.max_range):
            raise InputError(self.name, "sensor range and noise-model range disagree")


def _centred(width: int, height: int, fx: float, fy: float) -> Intrinsics:
    return Intrinsics(width, height, fx, fy, (width - 1) / 2, (height - 1) / 2)


def _from_fov(width: int, height: int, hfov_deg: float, vfov_deg: float) -> Intrinsics:
    return _centred(width, height, width / 2 / math.tan(math.radians(hfov_deg) / 2),
                    height / 2 / math.tan(math.radians(vfov_deg) / 2))


SENSORS: dict[str, SensorModel] = {
    "kinect": SensorModel("kinect", _centred(640, 480, 525.0, 525.0), 0.5, 5.0,
                          StructuredLightNoise(min_range=0.5, max_range=5.0)),
    "xtion": SensorModel("xtion", _centred(640, 480, 570.3, 570.3), 0.8, 3.5,
                         StructuredLightNoise(min_range=0.8, max_range=3.5)),
    "stereo": SensorModel("stereo", _centred(640, 480, 513.5, 513.5), 0.5, 6.0,
                          StereoNoise(min_range=0.5, max_range=6.0, baseline=0.12,
                                      focal_px=513.5)),
    "sr3000": SensorModel("sr3000", _from_fov(176, 144, 47.5, 39.6), 0.3, 7.5,
                          TimeOfFlightNoise(min_range=0.3, max_range=7.5)),
}


def get_sensor(name: str) -> SensorModel:
    """The preset called ``name``; InputError listing the known names otherwise."""
    return lookup(SENSORS, name, "sensor", "sensor")
