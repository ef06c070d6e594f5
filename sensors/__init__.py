"""Strain and contact sensors, mapped onto the field grid and injected into Ia / Ip."""

from .feedback import SensorFeedback
from .grid import GridMap
from .params import SensorParams

__all__ = ["GridMap", "SensorFeedback", "SensorParams"]
