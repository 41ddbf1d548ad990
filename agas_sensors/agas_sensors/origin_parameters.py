"""The three ENU-origin parameters of the nodes that place the ENU frame on the globe.

The GPS emulator (to turn truth into WGS84 fixes) and the trajectory planner (to tag the
plan it publishes) both declare ``origin_latitude_deg``, ``origin_longitude_deg`` and
``origin_ellipsoid_height_m``; this module declares them with one description and the ranges
of :class:`agas_sensors.geodesy.GeoOrigin`, and turns them into a validated origin.
"""

from __future__ import annotations

from agas_common.node_support import ConfigError, declare, refuse_renamed
from agas_sensors.geodesy import (
    GeoOrigin,
    MAX_ORIGIN_HEIGHT_M,
    MIN_ORIGIN_HEIGHT_M,
)
from rclpy.node import Node

RENAMED_ORIGIN_PARAMETERS = {'origin_altitude_m': 'origin_ellipsoid_height_m'}
"""Old origin parameter name -> new: an old name is refused with the new one named."""


def declare_origin(node: Node, latitude_deg: float, longitude_deg: float,
                   ellipsoid_height_m: float) -> dict[str, float]:
    """Declare the origin parameters on ``node`` with these defaults; return their values.

    The keys are the parameter names, which are also the config dataclass field names.

    Raises:
        ConfigError: if the node is given ``origin_altitude_m``, the old name of
            ``origin_ellipsoid_height_m``.
    """
    refuse_renamed(node, RENAMED_ORIGIN_PARAMETERS)
    return {
        'origin_latitude_deg': declare(
            node, 'origin_latitude_deg', latitude_deg,
            'geodetic latitude of the ENU origin (the target on the ground), deg',
            min_value=-90.0, max_value=90.0),
        'origin_longitude_deg': declare(
            node, 'origin_longitude_deg', longitude_deg, 'longitude of the ENU origin, deg east',
            min_value=-180.0, max_value=180.0),
        'origin_ellipsoid_height_m': declare(
            node, 'origin_ellipsoid_height_m', ellipsoid_height_m,
            'WGS84 ellipsoidal height of the ENU origin, m',
            min_value=MIN_ORIGIN_HEIGHT_M, max_value=MAX_ORIGIN_HEIGHT_M),
    }


def origin_from_parameters(latitude_deg: float, longitude_deg: float,
                           ellipsoid_height_m: float) -> GeoOrigin:
    """Return the origin of the parameter values; raise ConfigError when it is invalid."""
    try:
        return GeoOrigin(latitude_deg, longitude_deg, ellipsoid_height_m)
    except ValueError as error:
        raise ConfigError(f'origin: {error}') from None
