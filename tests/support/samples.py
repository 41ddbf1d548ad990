"""One fully populated sample message of every agas_msgs type (no default values left)."""

from __future__ import annotations

from typing import Any

from agas_msgs.msg import GuidanceStatus, PlannedTrajectory, PlantState, RiserCommand
from builtin_interfaces.msg import Time


def _stamp(sec: int, nanosec: int) -> Time:
    return Time(sec=sec, nanosec=nanosec)


def riser_command() -> RiserCommand:
    msg = RiserCommand()
    msg.header.stamp = _stamp(12, 500_000_000)
    msg.header.frame_id = 'base_link'
    msg.release_a, msg.release_b, msg.release_c, msg.release_d = True, True, False, False
    msg.inputs_used = 7
    msg.inputs_remaining = 18
    return msg


def planned_trajectory() -> PlannedTrajectory:
    msg = PlannedTrajectory()
    msg.header.stamp = _stamp(1, 2)
    msg.header.frame_id = 'enu'
    msg.plan_id = 'forecast-age-2.5h seed 42'
    msg.canopy = 'c9'
    msg.origin_latitude_deg = 33.0131
    msg.origin_longitude_deg = -114.2637
    msg.origin_ellipsoid_height_m = 105.25
    msg.target_east_m, msg.target_north_m = 0.5, -0.25
    msg.carp_east_m, msg.carp_north_m = -812.125, 433.0625
    msg.release_altitude_m = 1000.0
    msg.t_s = [0.0, 1.0, 2.0, 131.5]
    msg.altitude_m = [1000.0, 992.4, 984.8, 0.0]
    msg.east_m = [-812.125, -805.0, -798.5, 0.5]
    msg.north_m = [433.0625, 430.0, 427.25, -0.25]
    return msg


def guidance_status() -> GuidanceStatus:
    msg = GuidanceStatus()
    msg.header.stamp = _stamp(40, 0)
    msg.header.frame_id = 'enu'
    msg.mode = GuidanceStatus.MODE_TRACKING
    msg.faults = GuidanceStatus.FAULT_FIX_JUMP | GuidanceStatus.FAULT_STALE_FIX
    msg.fault_text = 'fix jump; stale fix'
    msg.altitude_m = 512.5
    msg.planned_east_m, msg.planned_north_m = -300.0, 150.0
    msg.error_east_m, msg.error_north_m = 120.0, -90.0
    msg.error_m = 150.0
    msg.cone_radius_m = 101.0
    msg.heading_deg = 271.25
    msg.control_on = True
    msg.inputs_used = 3
    msg.inputs_remaining = -1
    return msg


def plant_state() -> PlantState:
    msg = PlantState()
    msg.header.stamp = _stamp(77, 250_000_000)
    msg.header.frame_id = 'enu'
    msg.step = 77
    msg.t_s = 77.25
    msg.position_enu_m.x, msg.position_enu_m.y, msg.position_enu_m.z = -120.5, 64.25, 415.0
    msg.velocity_enu_m_s.x, msg.velocity_enu_m_s.y, msg.velocity_enu_m_s.z = 2.5, -1.25, -7.6
    msg.wind_enu_m_s.x, msg.wind_enu_m_s.y, msg.wind_enu_m_s.z = 3.0, -1.5, 0.0
    msg.heading_deg = 123.5
    msg.air_density_kg_m3 = 1.18
    msg.released = [False, True, True, False]
    msg.inputs_used = 4
    msg.landed = True
    return msg


SAMPLES = {
    'agas_msgs/msg/RiserCommand': riser_command,
    'agas_msgs/msg/PlannedTrajectory': planned_trajectory,
    'agas_msgs/msg/GuidanceStatus': guidance_status,
    'agas_msgs/msg/PlantState': plant_state,
}


def fields_of(msg: Any) -> dict[str, Any]:
    """Nested field -> value dict of a message (arrays as lists), for equality checks."""
    out: dict[str, Any] = {}
    for name in msg.get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(value, 'get_fields_and_field_types'):
            out[name] = fields_of(value)
        elif hasattr(value, 'tolist'):
            out[name] = value.tolist()
        elif isinstance(value, (list, tuple)):
            out[name] = list(value)
        else:
            out[name] = value
    return out
