"""``sensor_msgs/NavSatFix`` <-> geodetic coordinates: the one place that reads its fields.

Our geodetic coordinates are ``latitude_deg``, ``longitude_deg`` and
``ellipsoid_height_m`` (WGS84); ``altitude_m`` is always a height above the target
(ARCHITECTURE.md, Conventions). NavSatFix, which we cannot rename, calls the
ellipsoidal height ``altitude`` ("Positive is above the WGS 84 ellipsoid",
``sensor_msgs/msg/NavSatFix.msg``): these two functions are the only code that maps it.
The message is duck-typed (any object with the fields), so no ROS import is needed.
"""

from __future__ import annotations

from typing import Any, NamedTuple


class FixGeodetic(NamedTuple):
    """The position of a fix, WGS84."""

    latitude_deg: float
    longitude_deg: float
    ellipsoid_height_m: float


def fix_geodetic(msg: Any) -> FixGeodetic:
    """Return the position of a NavSatFix (``altitude`` is the ellipsoidal height)."""
    return FixGeodetic(float(msg.latitude), float(msg.longitude), float(msg.altitude))


def set_fix_geodetic(msg: Any, latitude_deg: float, longitude_deg: float,
                     ellipsoid_height_m: float) -> None:
    """Write a position into a NavSatFix (the ellipsoidal height goes to ``altitude``)."""
    msg.latitude = float(latitude_deg)
    msg.longitude = float(longitude_deg)
    msg.altitude = float(ellipsoid_height_m)
