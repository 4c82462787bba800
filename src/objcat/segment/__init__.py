"""Plane segmentation: region growing over normals into :class:`~objcat.geometry.plane.Plane`s."""

from typing import TYPE_CHECKING

from objcat.lazy import lazy_exports

if TYPE_CHECKING:
    from objcat.segment.params import (
        KINECT_FAR_PARAMS,
        KINECT_PARAMS,
        STEREO_PARAMS,
        SegmentationParams,
    )
    from objcat.segment.region_growing import Segmentation, segment_planes

__all__ = ["KINECT_FAR_PARAMS", "KINECT_PARAMS", "STEREO_PARAMS", "Segmentation",
           "SegmentationParams", "segment_planes"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "KINECT_FAR_PARAMS": "objcat.segment.params",
    "KINECT_PARAMS": "objcat.segment.params",
    "STEREO_PARAMS": "objcat.segment.params",
    "SegmentationParams": "objcat.segment.params",
    "Segmentation": "objcat.segment.region_growing",
    "segment_planes": "objcat.segment.region_growing",
})
