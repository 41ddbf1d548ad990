"""A synthetic GNSS log of a cargo drop from altitude, as a flight's own bag holds it.

Wall-clock stamps, NavSatFix on a driver's topic (``/gnss/fix``), at ``rate_hz``: a
cold start on the ground, a climb to exit height, the exit, a drogue down to the main
activation height, the main canopy to the ground, time on the ground. The descent rates
are given at sea level and scale with the ISA density (``v = v0 sqrt(rho0 / rho)``), as a
canopy's do, so a fit of the fixes can be checked against the number that made them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from agas_sensors.geodesy import GeoOrigin
from agas_sim_plant.atmosphere import air_density_kg_m3
import numpy as np

START_NS = 1_780_000_000 * 1_000_000_000
"""Wall-clock time of the first fix (2026-05-28 UTC)."""


@dataclass(frozen=True)
class FlightLog:
    """The fixes of a synthetic flight and the numbers that made them.

    Attributes:
        stamp_ns: (K,) header stamps, ns since the epoch.
        pos_local_m: (K, 3) east, north, height above the target, m (with noise).
        release_index: index of the exit (the first fix of the free descent).
        main_index: index of the main opening.
        touchdown_index: index of the first fix on the ground after the descent.
        main_sea_level_rate_m_s: the main canopy's equivalent sea-level descent rate.
    """

    stamp_ns: np.ndarray
    pos_local_m: np.ndarray
    release_index: int
    main_index: int
    touchdown_index: int
    main_sea_level_rate_m_s: float
    ground_msl_m: float


def flight_log(rng: np.random.Generator, *, rate_hz: float = 5.0, ground_s: float = 60.0,
               exit_height_m: float = 5500.0, drogue_rate_m_s: float = 30.0,
               main_height_m: float = 280.0, main_rate_m_s: float = 5.0,
               after_s: float = 120.0, ground_msl_m: float = 150.0,
               noise_up_m: float = 1.0) -> FlightLog:
    """Make the fixes of one flight (rates at sea level; see the module docstring)."""
    dt = 1.0 / rate_hz
    rho0 = float(air_density_kg_m3(0.0))
    east, north, up = [30_000.0], [-40_000.0], [0.0]
    phase: list[str] = ['ground']

    def add(d_east: float, d_north: float, d_up: float, name: str) -> None:
        east.append(east[-1] + d_east * dt)
        north.append(north[-1] + d_north * dt)
        up.append(max(up[-1] + d_up * dt, 0.0))
        phase.append(name)

    for _ in range(int(ground_s * rate_hz)):
        add(0.0, 0.0, 0.0, 'ground')
    for _ in range(int(20.0 * rate_hz)):  # taxi
        add(-8.0, 6.0, 0.0, 'taxi')
    while up[-1] < exit_height_m:  # climb at 80 m/s toward the drop zone
        add(-48.0, 64.0, min(12.0, (exit_height_m - up[-1]) / dt), 'climb')
    while north[-1] < -200.0:  # run in at 95 m/s
        add(-57.0, 76.0, 0.0, 'cruise')
    release = len(up)
    while up[-1] > main_height_m:
        rate = drogue_rate_m_s * np.sqrt(rho0 / float(air_density_kg_m3(up[-1] + ground_msl_m)))
        add(8.0, 2.0, -rate, 'drogue')
    main = len(up)
    while up[-1] > 0.0:
        rate = main_rate_m_s * np.sqrt(rho0 / float(air_density_kg_m3(up[-1] + ground_msl_m)))
        opened = (len(up) - main) * dt
        rate += (drogue_rate_m_s - main_rate_m_s) * np.exp(-opened / 0.7)  # opening
        add(3.0, 1.0, -rate, 'main')
    touchdown = len(up)
    for _ in range(int(after_s * rate_hz)):
        add(0.0, 0.0, 0.0, 'landed')
    pos = np.column_stack([east, north, up])
    pos += rng.normal(0.0, 1.0, pos.shape) * np.array([1.5, 1.5, noise_up_m])
    stamps = START_NS + np.round(np.arange(pos.shape[0]) * dt * 1e9).astype(np.int64)
    return FlightLog(stamps, pos, release, main, touchdown, main_rate_m_s, ground_msl_m)


def write_flight_bag(path: Path, log: FlightLog, origin: GeoOrigin, *,
                     topic: str = '/gnss/fix', plan_record=None) -> Path:
    """Write the log as NavSatFix messages (and a plan, if given) with mcap's writer."""
    from agas_common.conventions import qualified, TOPIC_PLAN
    from agas_tools.bag import message_definition
    from builtin_interfaces.msg import Time
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import NavSatFix, NavSatStatus

    lat, lon, alt = origin.local_to_geodetic(log.pos_local_m)
    with path.open('wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros2', library='gnss_flight')
        fix_type = 'sensor_msgs/msg/NavSatFix'
        schema = writer.register_schema(fix_type, 'ros2msg',
                                        message_definition(fix_type).encode())
        channel = writer.register_channel(topic, 'cdr', schema)
        if plan_record is not None:
            plan_type = 'agas_msgs/msg/PlannedTrajectory'
            plan_channel = writer.register_channel(
                qualified(TOPIC_PLAN, '/agas'), 'cdr', writer.register_schema(
                    plan_type, 'ros2msg', message_definition(plan_type).encode()))
            stamp = int(log.stamp_ns[0])
            writer.add_message(plan_channel, stamp, serialize_message(plan_record.to_msg(
                Time(sec=stamp // 10**9, nanosec=stamp % 10**9))), stamp)
        for k, stamp in enumerate(log.stamp_ns):
            msg = NavSatFix()
            msg.header.stamp = Time(sec=int(stamp) // 10**9, nanosec=int(stamp) % 10**9)
            msg.header.frame_id = 'gnss'
            msg.status.status = NavSatStatus.STATUS_FIX
            msg.status.service = NavSatStatus.SERVICE_GPS
            msg.latitude, msg.longitude, msg.altitude = float(lat[k]), float(lon[k]), \
                float(alt[k])
            msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN
            msg.position_covariance = [2.25, 0.0, 0.0, 0.0, 2.25, 0.0, 0.0, 0.0, 1.0]
            writer.add_message(channel, int(stamp) + 20_000_000, serialize_message(msg),
                               int(stamp) + 20_000_000)
        writer.finish()
    return path
