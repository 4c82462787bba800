"""Plane segmentation: region growing over normals into :class:`~objcat.geometry.plane.Plane`s."""

from objcat.segment.params import (
    KINECT_FAR_PARAMS,
    KINECT_PARAMS,
    STEREO_PARAMS,
    SegmentationParams,
)
from objcat.segment.region_growing import Segmentation, segment_planes

__all__ = ["KINECT_FAR_PARAMS", "KINECT_PARAMS", "STEREO_PARAMS", "Segmentation",
           "SegmentationParams", "segment_planes"]
