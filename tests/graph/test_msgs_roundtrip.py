"""Node-graph tier: every agas_msgs type crosses a process boundary intact."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from support.ros import wait_for
from support.samples import fields_of, SAMPLES

SUPPORT = Path(__file__).resolve().parents[1] / 'support'


def test_every_agas_msgs_type_round_trips_between_processes(ros_sandbox):
    """Publish each type in one process, receive in this one: every field is equal."""
    publisher = ros_sandbox.start_python('sample_publisher', '-c',
                                         'import sys; sys.path.insert(0, %r); '
                                         'from support.publish_samples import main; main()'
                                         % str(SUPPORT.parent))
    rclpy.init()
    node = rclpy.create_node('roundtrip_listener')
    received: dict[str, Any] = {}
    try:
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for type_name, make in SAMPLES.items():
            short = type_name.rsplit('/', 1)[1]

            def keep(msg: Any, t: str = type_name) -> None:
                received.setdefault(t, msg)

            node.create_subscription(type(make()), 'samples/' + short, keep, qos)
        wait_for(lambda: len(received) == len(SAMPLES) or publisher.poll() is not None,
                 timeout_s=30.0, spin=lambda: rclpy.spin_once(node, timeout_sec=0.1),
                 what='one message of every agas_msgs type')
        assert publisher.poll() is None, publisher.log_tail()
        for type_name, make in SAMPLES.items():
            assert fields_of(received[type_name]) == fields_of(make()), type_name
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
