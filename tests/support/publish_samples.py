"""Publish every agas_msgs sample on topic 'samples/<Type>' at 10 Hz until interrupted.

Run as a separate process by tests/graph/test_msgs_roundtrip.py.
"""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy
from support.samples import SAMPLES


def main() -> None:
    rclpy.init()
    node = rclpy.create_node('agas_sample_publisher')
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    pubs = []
    for type_name, make in SAMPLES.items():
        msg = make()
        pubs.append((node.create_publisher(type(msg), 'samples/' + type_name.rsplit('/', 1)[1],
                                           qos), msg))

    def publish() -> None:
        for pub, msg in pubs:
            pub.publish(msg)

    node.create_timer(0.1, publish)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
