"""Heading messages <-> compass headings: the one conversion the guidance node and replay use.

A heading arrives in one of the :data:`HEADING_MESSAGES` forms (``heading_source``): an ENU
orientation (``geometry_msgs/QuaternionStamped``, the orientation of a ``sensor_msgs/Imu``)
or a MAVROS-style ``std_msgs/Float64`` compass heading in degrees. :func:`heading_deg_of`
turns each into a compass heading (0 = north, clockwise, degrees), NaN when the message
carries none; the quaternion arithmetic is
:func:`agas_sensors.emulation.quaternion_to_heading_deg`.
"""

from __future__ import annotations

import math

from agas_sensors.emulation import quaternion_to_heading_deg
from geometry_msgs.msg import Quaternion, QuaternionStamped
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

HEADING_MESSAGES = {'quaternion': QuaternionStamped, 'imu': Imu, 'compass_hdg': Float64}
"""Message type of each ``heading_source``."""

QUATERNION_NORM_TOLERANCE = 0.1
"""A heading quaternion whose norm is not within 1 +- this is not an orientation."""


def quaternion_heading_deg(q: Quaternion) -> float:
    """Return the compass heading (deg) of an ENU orientation, NaN if it is not one."""
    xyzw = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in xyzw):
        return math.nan
    if abs(math.sqrt(sum(v * v for v in xyzw)) - 1.0) > QUATERNION_NORM_TOLERANCE:
        return math.nan
    return float(quaternion_to_heading_deg(list(xyzw)))


def heading_deg_of(msg: QuaternionStamped | Imu | Float64) -> float:
    """Return the compass heading (deg clockwise from north) of a heading message, NaN if none.

    One of the :data:`HEADING_MESSAGES` forms: an ENU orientation (``QuaternionStamped``,
    or an ``Imu`` whose ``orientation_covariance[0]`` is not -1, "no estimate"), or a
    MAVROS-style ``Float64`` heading in degrees.
    """
    if isinstance(msg, QuaternionStamped):
        return quaternion_heading_deg(msg.quaternion)
    if isinstance(msg, Imu):
        provided = msg.orientation_covariance[0] != -1.0
        return quaternion_heading_deg(msg.orientation) if provided else math.nan
    return float(msg.data)
