"""A synthetic but realistic drop on every graph topic, for the bag tier.

Content is a pure function of the step ``k`` (:func:`plan` and :func:`step_messages`), so a
test can rebuild exactly what was published. The canopy is released 1000 m above the
target at the CARP, sinks at 5 m/s while drifting to the target, and lands at the last
step (truth ``landed``, status ``MODE_LANDED``); fixes are truth plus a smooth error,
headings the true heading plus a smooth compass error, riser commands follow a fixed
release pattern.

Run as a process (``python tests/support/fake_drop.py --help``): waits until every
topic has a subscriber, publishes the plan (transient local) and one step per timer tick
(``/clock``, truth, fix, heading, riser command, status), logging every message sent as
one JSON line ``{"topic", "k", "stamp_ns", "sent_s"}`` (wall time) to ``--log``, then
keeps spinning until SIGINT.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
import time
from typing import Any

from agas_common.conventions import (
    GRAPH_TOPICS,
    NAMESPACE,
    qualified,
    TOPIC_CLOCK,
    TOPIC_FIX,
    TOPIC_HEADING,
    TOPIC_PLAN,
    TOPIC_RISER_COMMAND,
    TOPIC_STATUS,
    TOPIC_TRUTH,
)
from agas_msgs.msg import GuidanceStatus, PlannedTrajectory, PlantState, RiserCommand
from agas_sensors.compass import heading_deg_to_yaw_enu_rad, yaw_enu_rad_to_quaternion_xyzw
from agas_sensors.geodesy import enu_to_geodetic
from builtin_interfaces.msg import Time
from geometry_msgs.msg import QuaternionStamped
import numpy as np
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import NavSatFix, NavSatStatus

ORIGIN = (33.0131, -114.2637, 105.25)          # lat deg, lon deg, ellipsoidal height m
RELEASE_ALTITUDE_M = 1000.0
SINK_RATE_M_S = 5.0
CONTROL_PERIOD_S = 1.0
CARP_EN_M = (-812.0, 433.0)
TARGET_EN_M = (0.0, 0.0)
LANDING_OFFSET_EN_M = (12.5, -7.5)                # landing point - target: a 14.58 m miss
DEFAULT_STEPS = int(RELEASE_ALTITUDE_M / SINK_RATE_M_S)   # lands at step 200
CONE_RADIUS_AT_GROUND_M = 10.0
CONE_SLOPE = 0.1


def _stamp(t_s: float) -> Time:
    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def planned_en_m(altitude_m: float) -> tuple[float, float]:
    """Return the planned ENU (east, north) at an altitude: the line CARP -> target."""
    frac = 1.0 - altitude_m / RELEASE_ALTITUDE_M
    return (CARP_EN_M[0] + frac * (TARGET_EN_M[0] - CARP_EN_M[0]),
            CARP_EN_M[1] + frac * (TARGET_EN_M[1] - CARP_EN_M[1]))


def plan() -> PlannedTrajectory:
    """Build the straight-line PlannedTrajectory, one point every 10 s."""
    msg = PlannedTrajectory()
    msg.header.stamp = _stamp(0.0)
    msg.header.frame_id = 'enu'
    msg.plan_id = 'fake-drop straight line'
    msg.canopy = 'c9'
    msg.origin_latitude_deg, msg.origin_longitude_deg, msg.origin_ellipsoid_height_m = ORIGIN
    msg.target_east_m, msg.target_north_m = TARGET_EN_M
    msg.carp_east_m, msg.carp_north_m = CARP_EN_M
    msg.release_altitude_m = RELEASE_ALTITUDE_M
    times = np.arange(0.0, RELEASE_ALTITUDE_M / SINK_RATE_M_S + 1e-9, 10.0)
    altitudes = RELEASE_ALTITUDE_M - SINK_RATE_M_S * times
    msg.t_s = times.tolist()
    msg.altitude_m = altitudes.tolist()
    msg.east_m = [planned_en_m(a)[0] for a in altitudes]
    msg.north_m = [planned_en_m(a)[1] for a in altitudes]
    return msg


def truth_state(k: int, n_steps: int) -> dict[str, Any]:
    """Return the true state at step k: position (m), heading (deg), risers, landed."""
    t_s = k * CONTROL_PERIOD_S
    altitude_m = max(0.0, RELEASE_ALTITUDE_M - SINK_RATE_M_S * t_s * DEFAULT_STEPS / n_steps)
    east, north = planned_en_m(altitude_m)
    frac = 1.0 - altitude_m / RELEASE_ALTITUDE_M
    wander = 25.0 * math.sin(math.pi * frac)
    return {
        't_s': t_s,
        'pos': (east + wander + frac * LANDING_OFFSET_EN_M[0],
                north + 0.5 * wander + frac * LANDING_OFFSET_EN_M[1], altitude_m),
        'heading_deg': (30.0 + 2.5 * k) % 360.0,
        'released': release_pattern(k),
        'inputs_used': inputs_used(k),
        'landed': k >= n_steps,
    }


def release_pattern(k: int) -> tuple[bool, bool, bool, bool]:
    """Risers A-D released at step k: A for 5 steps every 20, then A+B for 3 steps."""
    phase = k % 20
    return (phase < 8, 5 <= phase < 8, False, 12 <= phase < 14)


def inputs_used(k: int) -> int:
    """Cumulative inputs (a riser going from held to released) up to step k."""
    count = 0
    previous = (False, False, False, False)
    for i in range(k + 1):
        current = release_pattern(i)
        count += sum(1 for a, b in zip(previous, current) if b and not a)
        previous = current
    return count


def gps_error_enu_m(k: int) -> tuple[float, float, float]:
    """Smooth GPS error at step k, ENU m."""
    return (4.0 * math.sin(k / 7.0), -3.0 * math.cos(k / 11.0), 6.0 * math.sin(k / 13.0))


def compass_error_deg(k: int) -> float:
    """Smooth compass error at step k, deg."""
    return 3.0 * math.sin(k / 5.0)


def step_messages(k: int, n_steps: int = DEFAULT_STEPS) -> list[tuple[str, Any]]:
    """Build the messages of step k in publishing order: (relative topic, message)."""
    state = truth_state(k, n_steps)
    stamp = _stamp(state['t_s'])
    x, y, z = state['pos']

    clock = Clock()
    clock.clock = stamp

    truth = PlantState()
    truth.header.stamp, truth.header.frame_id = stamp, 'enu'
    truth.step = k
    truth.t_s = state['t_s']
    truth.position_enu_m.x, truth.position_enu_m.y, truth.position_enu_m.z = x, y, z
    truth.velocity_enu_m_s.x, truth.velocity_enu_m_s.y = 4.06, -2.165
    truth.velocity_enu_m_s.z = -SINK_RATE_M_S if not state['landed'] else 0.0
    truth.wind_enu_m_s.x, truth.wind_enu_m_s.y, truth.wind_enu_m_s.z = 3.5, -1.25, 0.0
    truth.heading_deg = state['heading_deg']
    truth.air_density_kg_m3 = 1.225 - 1.1e-4 * z
    truth.released = list(state['released'])
    truth.inputs_used = state['inputs_used']
    truth.landed = state['landed']

    error = gps_error_enu_m(k)
    lat, lon, alt = enu_to_geodetic(np.array([x + error[0], y + error[1], z + error[2]]),
                                    *ORIGIN)
    fix = NavSatFix()
    fix.header.stamp, fix.header.frame_id = stamp, 'gps'
    fix.status.status = NavSatStatus.STATUS_FIX
    fix.status.service = NavSatStatus.SERVICE_GPS
    fix.latitude, fix.longitude, fix.altitude = float(lat), float(lon), float(alt)
    fix.position_covariance = [25.0, 0.0, 0.0, 0.0, 25.0, 0.0, 0.0, 0.0, 64.0]
    fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_DIAGONAL_KNOWN

    measured_deg = (state['heading_deg'] + compass_error_deg(k)) % 360.0
    q = yaw_enu_rad_to_quaternion_xyzw(heading_deg_to_yaw_enu_rad(measured_deg))
    heading = QuaternionStamped()
    heading.header.stamp, heading.header.frame_id = stamp, 'base_link'
    heading.quaternion.x, heading.quaternion.y = float(q[0]), float(q[1])
    heading.quaternion.z, heading.quaternion.w = float(q[2]), float(q[3])

    command = RiserCommand()
    command.header.stamp, command.header.frame_id = stamp, 'base_link'
    (command.release_a, command.release_b, command.release_c,
     command.release_d) = state['released']
    command.inputs_used = state['inputs_used']
    command.inputs_remaining = 40 - state['inputs_used']

    plan_e, plan_n = planned_en_m(z + error[2])
    err_e, err_n = x + error[0] - plan_e, y + error[1] - plan_n
    status = GuidanceStatus()
    status.header.stamp, status.header.frame_id = stamp, 'enu'
    status.altitude_m = z + error[2]
    status.planned_east_m, status.planned_north_m = plan_e, plan_n
    status.error_east_m, status.error_north_m = err_e, err_n
    status.error_m = math.hypot(err_e, err_n)
    status.cone_radius_m = CONE_RADIUS_AT_GROUND_M + CONE_SLOPE * max(0.0, z)
    status.control_on = status.error_m > status.cone_radius_m
    status.mode = (GuidanceStatus.MODE_LANDED if state['landed']
                   else GuidanceStatus.MODE_TRACKING if status.control_on
                   else GuidanceStatus.MODE_DRIFTING)
    status.faults = GuidanceStatus.FAULT_NONE
    status.fault_text = ''
    status.heading_deg = measured_deg
    status.inputs_used = state['inputs_used']
    status.inputs_remaining = 40 - state['inputs_used']

    return [(TOPIC_CLOCK, clock), (TOPIC_TRUTH, truth), (TOPIC_FIX, fix),
            (TOPIC_HEADING, heading), (TOPIC_RISER_COMMAND, command), (TOPIC_STATUS, status)]


def stamp_ns(msg: Any) -> int:
    """Header stamp (or clock value) of a message, ns."""
    stamp = msg.clock if isinstance(msg, Clock) else msg.header.stamp
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def main(argv: list[str] | None = None) -> int:
    """Publish the fake drop (see the module docstring)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import HistoryPolicy, QoSProfile

    parser = argparse.ArgumentParser(description=__doc__.split('\n', 1)[0])
    parser.add_argument('--steps', type=int, default=DEFAULT_STEPS,
                        help='steps to publish; the drop lands at the last one')
    parser.add_argument('--rate-hz', type=float, default=100.0, help='steps per wall second')
    parser.add_argument('--namespace', default=NAMESPACE)
    parser.add_argument('--log', type=Path, required=True, help='JSON-lines log of sends')
    parser.add_argument('--wait-s', type=float, default=30.0,
                        help='give up if no subscriber on every topic after this, s')
    args = parser.parse_args(argv)

    rclpy.init()
    node = rclpy.create_node('fake_drop')
    # The graph's QoS, with a history that holds the whole drop: at 100 steps per wall
    # second a reliable writer's KEEP_LAST depth of 10 (the command streams') is 0.1 s, and
    # a recorder stalled longer on a loaded machine would lose the overwritten samples.
    publishers = {rel: node.create_publisher(
        type(_example(rel)), qualified(rel, args.namespace),
        QoSProfile(reliability=qos.reliability, durability=qos.durability,
                   history=HistoryPolicy.KEEP_LAST, depth=max(qos.depth, args.steps + 2)))
        for rel, (_type, qos) in GRAPH_TOPICS.items()}
    log = open(args.log, 'w', buffering=1)
    state = {'k': 0, 'started': False}
    deadline = time.monotonic() + args.wait_s

    def send(rel: str, k: int, msg: Any) -> None:
        publishers[rel].publish(msg)
        log.write(json.dumps({'topic': rel, 'k': k, 'stamp_ns': stamp_ns(msg),
                              'sent_s': time.time()}) + '\n')

    def tick() -> None:
        if not state['started']:
            if all(p.get_subscription_count() > 0 for p in publishers.values()):
                state['started'] = True
                send(TOPIC_PLAN, -1, plan())
            elif time.monotonic() > deadline:
                print('fake_drop: no subscriber on every topic', file=sys.stderr)
                raise SystemExit(3)
            return
        k = state['k']
        if k > args.steps:
            return
        for rel, msg in step_messages(k, args.steps):
            send(rel, k, msg)
        state['k'] = k + 1
        if k == args.steps:
            log.write(json.dumps({'done': True, 'sent_s': time.time()}) + '\n')

    node.create_timer(1.0 / args.rate_hz, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        log.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _example(relative: str) -> Any:
    return {TOPIC_CLOCK: Clock, TOPIC_TRUTH: PlantState, TOPIC_FIX: NavSatFix,
            TOPIC_HEADING: QuaternionStamped, TOPIC_PLAN: PlannedTrajectory,
            TOPIC_RISER_COMMAND: RiserCommand, TOPIC_STATUS: GuidanceStatus}[relative]()


if __name__ == '__main__':
    sys.exit(main())
