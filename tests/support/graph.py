"""Helpers of the node-graph tests: run `agas sitl`, listen to the graph, read its output."""

from __future__ import annotations

from dataclasses import dataclass, field
import os
from pathlib import Path
import queue
import re
import subprocess
import sys
import threading
import time
from typing import Any

from agas_common.conventions import GRAPH_TOPICS, listening_qos, NAMESPACE, qualified, TOPIC_PLAN
from agas_msgs.msg import GuidanceStatus, PlannedTrajectory, PlantState, RiserCommand
from geometry_msgs.msg import QuaternionStamped
from rclpy.node import Node
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import NavSatFix

#: The Python class of each documented graph type (conventions.GRAPH_TOPICS).
MESSAGE_CLASSES = {
    'rosgraph_msgs/msg/Clock': Clock,
    'agas_msgs/msg/PlantState': PlantState,
    'sensor_msgs/msg/NavSatFix': NavSatFix,
    'geometry_msgs/msg/QuaternionStamped': QuaternionStamped,
    'agas_msgs/msg/PlannedTrajectory': PlannedTrajectory,
    'agas_msgs/msg/RiserCommand': RiserCommand,
    'agas_msgs/msg/GuidanceStatus': GuidanceStatus,
}

_STARTED = re.compile(r'started (\S+)\s+pid (\d+)')


@dataclass
class GraphListener:
    """Subscribes to every stream of the graph; keeps all messages.

    Each subscription has the documented type and the reliability and durability of the
    documented QoS, with a deep history (``agas_common.conventions.listening_qos``) so that a
    test process slower than the graph loses nothing.
    """

    node: Node
    received: dict[str, list[Any]] = field(default_factory=dict)
    subscriptions: dict[str, Subscription] = field(default_factory=dict)

    @classmethod
    def attach(cls, node: Node) -> GraphListener:
        """Subscribe ``node`` to every topic of conventions.GRAPH_TOPICS."""
        listener = cls(node)
        for topic, (type_name, qos) in GRAPH_TOPICS.items():
            listener.received[topic] = []
            deep = qos if topic == TOPIC_PLAN else listening_qos(qos)
            listener.subscriptions[topic] = node.create_subscription(
                MESSAGE_CLASSES[type_name], qualified(topic, NAMESPACE),
                listener.received[topic].append, deep)
        return listener

    def matched(self, *topics: str) -> bool:
        """Tell whether each of these subscriptions has matched a publisher."""
        return all(self.subscriptions[t].get_publisher_count() > 0 for t in topics)


class SitlProcess:
    """`agas sitl` as a child process, its stdout read line by line on a thread."""

    def __init__(self, *args: str, cwd: Path) -> None:
        env = dict(os.environ)
        env['PYTHONUNBUFFERED'] = '1'
        self.popen = subprocess.Popen(
            [sys.executable, '-m', 'agas_tools.cli', 'sitl', *args], cwd=cwd, env=env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True)
        self.lines: queue.Queue[str] = queue.Queue()
        self.stdout: list[str] = []
        self.stderr: list[str] = []
        self.pids: dict[str, int] = {}
        self._readers = [
            threading.Thread(target=self._read, args=(self.popen.stdout, self.lines.put),
                             daemon=True),
            threading.Thread(target=self._read, args=(self.popen.stderr, self.stderr.append),
                             daemon=True)]
        for reader in self._readers:
            reader.start()

    @staticmethod
    def _read(stream: Any, sink: Any) -> None:
        for line in stream:
            sink(line)

    def wait_for_line(self, pattern: str, timeout_s: float) -> re.Match[str]:
        """Return the match of the first stdout line matching ``pattern`` (fail on timeout)."""
        deadline = time.monotonic() + timeout_s
        regex = re.compile(pattern)
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                raise AssertionError(f'no line matching {pattern!r} within {timeout_s} s; '
                                     f'stdout so far:\n' + ''.join(self.stdout)
                                     + '\nstderr:\n' + ''.join(self.stderr))
            try:
                line = self.lines.get(timeout=min(remaining, 0.2))
            except queue.Empty:
                if self.popen.poll() is not None and self.lines.empty():
                    raise AssertionError(f'agas sitl exited ({self.popen.returncode}) before '
                                         f'a line matching {pattern!r}:\n'
                                         + ''.join(self.stdout) + '\nstderr:\n'
                                         + ''.join(self.stderr)) from None
                continue
            self.stdout.append(line)
            started = _STARTED.search(line)
            if started:
                self.pids[started.group(1)] = int(started.group(2))
            match = regex.search(line)
            if match:
                return match

    def finish(self, timeout_s: float) -> tuple[int, str, str]:
        """Wait for the exit; return (exit code, all stdout, all stderr)."""
        try:
            self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.kill()
            raise AssertionError(f'agas sitl did not exit within {timeout_s} s') from None
        for reader in self._readers:
            reader.join(timeout=5.0)
        while not self.lines.empty():
            line = self.lines.get()
            self.stdout.append(line)
            started = _STARTED.search(line)
            if started:
                self.pids[started.group(1)] = int(started.group(2))
        return self.popen.returncode, ''.join(self.stdout), ''.join(self.stderr)

    def kill(self) -> None:
        """Kill agas sitl and whatever it started (test clean-up after a failure)."""
        for pid in self.pids.values():
            try:
                os.killpg(pid, 9)
            except ProcessLookupError:
                pass
        try:
            os.killpg(self.popen.pid, 9)
        except ProcessLookupError:
            pass
        self.popen.wait()
