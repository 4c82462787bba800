"""Camera models: intrinsics, sensor presets, noise models and the depth simulator."""

from typing import TYPE_CHECKING

from objcat.lazy import lazy_exports

if TYPE_CHECKING:
    from objcat.camera import Intrinsics
    from objcat.sensors.presets import SENSORS, SensorModel, get_sensor

__all__ = ["SENSORS", "Intrinsics", "SensorModel", "get_sensor"]

__getattr__, __dir__ = lazy_exports(__name__, {
    "Intrinsics": "objcat.camera",
    "SENSORS": "objcat.sensors.presets",
    "SensorModel": "objcat.sensors.presets",
    "get_sensor": "objcat.sensors.presets",
})
