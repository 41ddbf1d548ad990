"""FoxgloveBridgeNode: the graph's topics, live, on a Foxglove WebSocket server.

``agas sitl --foxglove`` and ``agas fly --foxglove`` start this node; Foxglove (the
desktop app or the web app: *Open connection* -> *Foxglove WebSocket*,
``ws://HOST:PORT``) then shows the drop as it flies, with the layout
``tools/foxglove/agas_layout.json``.

The server is the ``foxglove-sdk`` package's (``foxglove.start_server``). Every topic of
the ROS graph (this domain) whose message definition is installed is advertised as a
channel with message encoding ``cdr`` and a ``ros2msg`` schema built by
:func:`agas_tools.bag.definitions.message_definition`, the one schema text the bags carry too,
so Foxglove decodes the live view exactly as it decodes a recording. The messages are
forwarded as the CDR bytes they arrived in (raw subscriptions, no deserialization).

* Channels: every topic of the graph's conventions (``RECORDED_TOPICS`` in this node's
  namespace) has its channel before the server accepts a viewer, so a viewer sees them all
  from its first connection; the subscription follows when the topic has a publisher. The
  ROS graph is looked at every ``discovery_period_s`` (wall time); any other topic gets its
  channel and subscription then. ``/parameter_events`` is left out. (foxglove-sdk 0.30.3
  sends the advertisement of a channel created while a viewer is connected before it
  accepts that viewer's subscription to it, so a fast viewer can be told "Unknown channel
  ID" for such a late topic; reconnecting the viewer shows it.)
* QoS: transient local (and reliable) where every publisher of the topic offers it (the
  plan and its Path: a late joiner gets them), best effort otherwise, so the bridge never
  holds up a reliable lockstep publisher. The latest message of a transient-local topic
  is sent again to each client that subscribes to it, so a viewer that connects after
  the plan was published still sees it.
* Time: log time is the node's clock (sim time with ``use_sim_time``); with sim time the
  server also broadcasts the ``/clock`` time (the ``time`` capability), so Foxglove's
  timeline follows the simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import threading
from typing import Any

from agas_common.conventions import (
    AUXILIARY_TOPICS,
    qualified,
    RECORDED_TOPICS,
    TOPIC_CLOCK,
)
from agas_common.node_support import ConfigError, declare, run_node
from agas_tools.bag import (
    message_definition,
    MESSAGE_ENCODING,
    MessageDefinitionError,
    SCHEMA_ENCODING,
)
from agas_tools.recorder_node import leading_stamp_ns, message_class, RecorderError
import foxglove
from foxglove.websocket import Capability, ChannelView, Client, ServerListener
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NODE_NAME = 'foxglove_bridge'
DEFAULT_PORT = 8765
"""Foxglove's usual WebSocket port."""
SKIPPED_TOPICS = frozenset({'/parameter_events'})
SUBSCRIPTION_DEPTH = 100


@dataclass
class BridgedTopic:
    """One ROS topic forwarded to one Foxglove channel."""

    name: str
    type_name: str
    channel: foxglove.Channel
    latched: bool = False
    subscribed: bool = False
    last: bytes | None = None


def bridge_qos(offered: list[QoSProfile]) -> QoSProfile:
    """Choose the subscription QoS for the publishers' offered profiles.

    Transient local + reliable if every publisher offers it (a latched topic), else best
    effort + volatile (hears reliable and best-effort publishers, never blocks them).
    """
    latched = bool(offered) and all(
        q.durability == DurabilityPolicy.TRANSIENT_LOCAL
        and q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    if latched:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SUBSCRIPTION_DEPTH,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


class _Listener(ServerListener):
    """Server callbacks: re-send the latest latched message to a new subscriber."""

    def __init__(self, bridge: 'FoxgloveBridgeNode') -> None:
        self._bridge = bridge

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self._bridge.resend_latched(channel.topic)


class FoxgloveBridgeNode(Node):
    """Forwards every topic of the graph to a Foxglove WebSocket server (module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        port = int(declare(self, 'port', DEFAULT_PORT, 'TCP port of the Foxglove WebSocket '
                           'server', min_value=1, max_value=65535))
        host = str(declare(self, 'host', '127.0.0.1', 'address the server listens on '
                           "('0.0.0.0': every interface, to watch from another machine)"))
        period_s = float(declare(self, 'discovery_period_s', 1.0, 'how often new topics '
                                 'are looked for, s (wall time)', min_value=0.05,
                                 max_value=60.0))
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self._lock = threading.Lock()
        self._topics: dict[str, BridgedTopic] = {}
        self._refused: set[str] = set()
        capabilities = [Capability.Time] if self._sim_time else []
        known = {relative: type_name for relative, (type_name, _qos) in RECORDED_TOPICS.items()}
        for relative, type_name in {**known, **AUXILIARY_TOPICS}.items():
            self._channel(qualified(relative, self.get_namespace()), type_name)
        self._discover()
        try:
            self._server = foxglove.start_server(
                name=f'AGAS {self.get_namespace()}', host=host, port=port,
                capabilities=capabilities, server_listener=_Listener(self),
                supported_encodings=[MESSAGE_ENCODING])
        except Exception as error:  # the SDK raises its own error types (port in use, ...)
            raise ConfigError(f'cannot start the Foxglove server on {host}:{port}: '
                              f'{error}') from None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(period_s, self._discover, clock=self._steady)
        self.get_logger().info(f'Foxglove WebSocket server on ws://{host}:{port} '
                               f'(sim time {self._sim_time})')

    # ------------------------------------------------------------------ topics

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            topic = self._topics.get(name)
            if (topic is not None and topic.subscribed) or name in self._refused \
                    or name in SKIPPED_TOPICS:
                continue
            if len(types) != 1:
                self._refuse(name, f'it has {len(types)} types')
                continue
            if topic is not None and topic.type_name != types[0]:
                self._refuse(name, f'its type is {types[0]}, not {topic.type_name}')
                continue
            if topic is None:
                topic = self._channel(name, types[0])
            if topic is not None:
                self._subscribe(topic)

    def _refuse(self, name: str, why: str) -> None:
        self._refused.add(name)
        self.get_logger().warning(f'{name} is not forwarded: {why}')

    def _channel(self, name: str, type_name: str) -> BridgedTopic | None:
        """Advertise a channel for a topic (its subscription comes with a publisher)."""
        try:
            schema = message_definition(type_name)
            message_class(type_name)
        except (MessageDefinitionError, RecorderError, ValueError) as error:
            self._refuse(name, str(error))
            return None
        channel = foxglove.Channel(
            name, message_encoding=MESSAGE_ENCODING,
            schema=foxglove.Schema(name=type_name, encoding=SCHEMA_ENCODING,
                                   data=schema.encode('utf-8')))
        topic = BridgedTopic(name, type_name, channel)
        with self._lock:
            self._topics[name] = topic
        return topic

    def _subscribe(self, topic: BridgedTopic) -> None:
        """Subscribe to a topic's publishers, with the QoS they offer (look again later)."""
        offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic.name)]
        if not offered:
            return  # only subscribers so far: look again later
        qos = bridge_qos(offered)
        with self._lock:
            topic.latched = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            topic.subscribed = True
        self.create_subscription(message_class(topic.type_name), topic.name,
                                 functools.partial(self._forward, topic), qos, raw=True)

    # ------------------------------------------------------------------ messages

    def _forward(self, topic: BridgedTopic, data: bytes) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if topic.latched:
            with self._lock:
                topic.last = data
        topic.channel.log(data, log_time=now_ns)
        if self._sim_time and topic.name == TOPIC_CLOCK:
            stamp_ns = leading_stamp_ns(data)
            if stamp_ns is not None:
                self._server.broadcast_time(stamp_ns)

    def resend_latched(self, name: str) -> None:
        """Log the latest message of a transient-local topic again (a client subscribed)."""
        with self._lock:
            topic = self._topics.get(name)
            data = topic.last if topic is not None and topic.latched else None
        if topic is not None and data is not None:
            topic.channel.log(data, log_time=self.get_clock().now().nanoseconds)

    def destroy_node(self) -> Any:
        """Stop the server, then destroy the node."""
        self._server.stop()
        return super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script ``foxglove_bridge``."""
    return run_node(FoxgloveBridgeNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
