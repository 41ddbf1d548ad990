r"""Publish a recorded drop's GPS and compass streams as real drivers would, with faults.

Run as a separate process by ``tests/graph/test_hardware_profile.py``::

    python tests/support/driver_replay.py --bag BAG --period 0.1 --fix-topic /gps/fix \
        --quaternion-topic /ahrs/heading --imu-topic /ahrs/imu \
        --compass-hdg-topic /mavros/global_position/compass_hdg \
        --faults '[[20, "no_fix"], [30, "nan_heading"]]' --log driver.jsonl

Like a driver, and unlike the lockstep emulators, it keeps its own timing (step ``k`` of
the bag at ``start + k * period`` of wall time, the heading first and the fix
``fix_delay * period`` later, after ``--lead-in-s`` of headings alone), stamps every
message with the wall clock at publication (the bag's sim-time stamps re-based to now),
and publishes with the sensor-data QoS
(best effort, keep last 5): ``sensor_msgs/NavSatFix`` and the heading in each form asked
for: ``geometry_msgs/QuaternionStamped``, ``sensor_msgs/Imu`` (orientation; ENU yaw per
REP-103 / REP-145) and ``std_msgs/Float64`` degrees (MAVROS ``compass_hdg``, no stamp).

Faults, one per listed step ``k`` (the step's fix or heading is replaced):

=================  =============================================================
``no_fix``         fix status STATUS_NO_FIX (-1)
``unknown``        fix status STATUS_UNKNOWN (-2)
``nan_lat``        latitude NaN
``inf_alt``        altitude +inf
``jump``           fix 2 km north of the recorded one
``out_of_order``   fix stamped 50 ms before the previous fix
``future``         fix stamped 30 s ahead of the clock
``gap``            no fix for ``--gap-s`` wall seconds before step k (the heading of
                   step k-1 goes on at the step period); then step k as recorded
``nan_heading``    every heading form of step k NaN
``missing_heading`` no heading for steps k .. k + ``--missing-steps`` - 1
=================  =============================================================

Every fix published is logged as a JSON line (step, fault, stamp, whether a heading
went with the step) to ``--log``; the gap's start and end too. Exit code 0 when done, 3
if the subscribers do not match in time.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
import time
from typing import Any, IO

from agas_common.node_support import ns_to_stamp
from agas_sensors.emulation import quaternion_to_heading_deg
from agas_tools.bag import load_drop
from geometry_msgs.msg import Quaternion, QuaternionStamped
import numpy as np
import rclpy
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import Imu, NavSatFix, NavSatStatus
from std_msgs.msg import Float64

FIX_FAULTS = ('no_fix', 'unknown', 'nan_lat', 'inf_alt', 'jump', 'out_of_order', 'future')
HEADING_FAULTS = ('nan_heading', 'missing_heading')
FAULTS = (*FIX_FAULTS, 'gap', *HEADING_FAULTS)
JUMP_M = 2000.0
METRES_PER_DEG_LAT = 111_320.0
EXIT_NOT_MATCHED = 3


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """Return the options (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--bag', type=Path, required=True)
    parser.add_argument('--period', type=float, default=0.1, help='wall s per bag step')
    parser.add_argument('--fix-delay', type=float, default=0.4,
                        help='fix after the heading, fraction of the period')
    parser.add_argument('--fix-topic', required=True)
    parser.add_argument('--quaternion-topic')
    parser.add_argument('--imu-topic')
    parser.add_argument('--compass-hdg-topic')
    parser.add_argument('--faults', default='[]', help='JSON list of [step, fault]')
    parser.add_argument('--gap-s', type=float, default=2.0)
    parser.add_argument('--missing-steps', type=int, default=8)
    parser.add_argument('--first-step', type=int, default=0)
    parser.add_argument('--last-step', type=int, default=-1, help='-1: the last of the bag')
    parser.add_argument('--wait-subscribers', type=int, default=1,
                        help='subscriptions the fix topic needs before the first step (each '
                             'heading topic needs one)')
    parser.add_argument('--lead-in-s', type=float, default=1.0,
                        help='wall s of headings alone before the first fix (a compass is '
                             'on before the receiver has a fix)')
    parser.add_argument('--log', type=Path, required=True)
    args = parser.parse_args(argv)
    args.faults = {int(step): kind for step, kind in json.loads(args.faults)}
    unknown = sorted(set(args.faults.values()) - set(FAULTS))
    if unknown:
        parser.error(f'unknown faults {unknown}; known: {FAULTS}')
    return args


class DriverReplay:
    """The publishers and the schedule of one replay."""

    def __init__(self, node: Node, args: argparse.Namespace, log: IO[str]) -> None:
        self.node = node
        self.args = args
        self.log = log
        drop = load_drop(args.bag)
        if not len(drop.fixes) or len(drop.fixes) != len(drop.headings) or \
                not np.array_equal(drop.fixes.stamp_s, drop.headings.stamp_s):
            raise SystemExit(f'{args.bag}: needs one heading per fix, stamped alike')
        self.fixes = drop.fixes
        self.quaternions = drop.headings.quaternion_xyzw
        qos = qos_profile_sensor_data
        self.fix_pub = node.create_publisher(NavSatFix, args.fix_topic, qos)
        self.heading_pubs: list[tuple[str, Publisher]] = []
        for form, topic, msg_type in (('quaternion', args.quaternion_topic, QuaternionStamped),
                                      ('imu', args.imu_topic, Imu),
                                      ('compass_hdg', args.compass_hdg_topic, Float64)):
            if topic:
                self.heading_pubs.append((form, node.create_publisher(msg_type, topic, qos)))
        self.last_fix_ns = 0
        missing: set[int] = set()
        for step, kind in args.faults.items():
            if kind == 'missing_heading':
                missing.update(range(step, step + args.missing_steps))
        self.missing_headings = missing

    def matched(self) -> bool:
        """Tell whether every topic has its subscribers."""
        need = self.args.wait_subscribers
        return self.fix_pub.get_subscription_count() >= need and all(
            pub.get_subscription_count() >= 1 for _, pub in self.heading_pubs)

    def now_ns(self) -> int:
        """Wall clock (the node's ROS clock, use_sim_time false), ns."""
        return self.node.get_clock().now().nanoseconds

    def write(self, **record: Any) -> None:
        """Log one JSON line."""
        self.log.write(json.dumps(record) + '\n')
        self.log.flush()

    def publish_heading(self, k: int, nan: bool = False) -> None:
        """Publish step k's heading in every form, stamped now."""
        xyzw = [math.nan] * 4 if nan else [float(v) for v in self.quaternions[k]]
        stamp = ns_to_stamp(self.now_ns())
        quaternion = Quaternion(x=xyzw[0], y=xyzw[1], z=xyzw[2], w=xyzw[3])
        for form, pub in self.heading_pubs:
            if form == 'quaternion':
                msg = QuaternionStamped(quaternion=quaternion)
                msg.header.stamp, msg.header.frame_id = stamp, 'enu'
            elif form == 'imu':
                msg = Imu(orientation=quaternion)
                msg.header.stamp, msg.header.frame_id = stamp, 'imu_link'
                msg.orientation_covariance = [1e-3, 0.0, 0.0, 0.0, 1e-3, 0.0, 0.0, 0.0, 1e-3]
                msg.angular_velocity_covariance[0] = -1.0  # not provided
                msg.linear_acceleration_covariance[0] = -1.0
            else:
                heading_deg = math.nan if nan else float(quaternion_to_heading_deg(xyzw))
                msg = Float64(data=heading_deg)
            pub.publish(msg)

    def publish_fix(self, k: int, kind: str, heading_sent: bool) -> None:
        """Publish step k's fix, stamped now (or as its fault says), and log it."""
        f = self.fixes
        msg = NavSatFix()
        msg.header.frame_id = 'gps'
        msg.status.status = int(f.status[k])
        msg.status.service = NavSatStatus.SERVICE_GPS
        msg.latitude, msg.longitude, msg.altitude = (float(f.latitude_deg[k]),
                                                     float(f.longitude_deg[k]),
                                                     float(f.ellipsoid_height_m[k]))
        msg.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN
        stamp_ns = self.now_ns()
        if kind == 'no_fix':
            msg.status.status = NavSatStatus.STATUS_NO_FIX
        elif kind == 'unknown':
            msg.status.status = NavSatStatus.STATUS_UNKNOWN
        elif kind == 'nan_lat':
            msg.latitude = math.nan
        elif kind == 'inf_alt':
            msg.altitude = math.inf
        elif kind == 'jump':
            msg.latitude += JUMP_M / METRES_PER_DEG_LAT
        elif kind == 'out_of_order':
            stamp_ns = self.last_fix_ns - 50_000_000
        elif kind == 'future':
            stamp_ns += 30_000_000_000
        msg.header.stamp = ns_to_stamp(stamp_ns)
        self.fix_pub.publish(msg)
        if kind not in ('out_of_order', 'future'):
            self.last_fix_ns = stamp_ns
        self.write(step=k, fault=kind, stamp_ns=stamp_ns, heading=heading_sent,
                   sent_ns=self.now_ns())

    def run(self) -> None:
        """Publish the steps on schedule."""
        args = self.args
        last = args.last_step if args.last_step >= 0 else len(self.fixes) - 1
        slot_s = time.monotonic()
        end_s = slot_s + args.lead_in_s
        while slot_s < end_s:
            _sleep_until(slot_s)
            self.publish_heading(args.first_step)
            slot_s += args.period
        for k in range(args.first_step, last + 1):
            kind = args.faults.get(k, 'good')
            if kind == 'gap':
                self.write(event='gap_start', step=k, sent_ns=self.now_ns())
                end_s = slot_s + args.gap_s
                while slot_s < end_s:  # the compass goes on, the GPS is silent
                    _sleep_until(slot_s)
                    self.publish_heading(max(k - 1, 0))
                    slot_s += args.period
                self.write(event='gap_end', step=k, sent_ns=self.now_ns())
            _sleep_until(slot_s)
            heading_sent = k not in self.missing_headings
            if heading_sent:
                self.publish_heading(k, nan=kind == 'nan_heading')
            _sleep_until(slot_s + args.fix_delay * args.period)
            self.publish_fix(k, kind, heading_sent)
            slot_s += args.period
        self.write(event='done', sent_ns=self.now_ns())


def _sleep_until(t_s: float) -> None:
    """Keep the driver's own schedule (monotonic clock)."""
    delay = t_s - time.monotonic()
    if delay > 0.0:
        time.sleep(delay)


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    args = parse_args(argv)
    rclpy.init()
    node = rclpy.create_node('driver_replay')
    try:
        with open(args.log, 'w', encoding='utf-8') as log:
            replay = DriverReplay(node, args, log)
            deadline = time.monotonic() + 30.0
            while not replay.matched():
                if time.monotonic() > deadline:
                    print('driver_replay: subscribers did not match within 30 s',
                          file=sys.stderr)
                    return EXIT_NOT_MATCHED
                rclpy.spin_once(node, timeout_sec=0.05)
            replay.run()
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
