"""LockstepSensorNode: the lockstep contract shared by the sensor emulator nodes.

On each truth message (``agas_msgs/PlantState``) of step ``k`` that is not landed, and
once the :class:`~agas_common.node_support.SubscriberGate` of the output topic is open, a
sensor node publishes one message for step ``k``. The message of the latest step is
cached, so the same step received twice (a re-sent truth) publishes the same message.
Before the gate opens truth is ignored: the plant re-sends the step.

Health (``/diagnostics``, :class:`~agas_common.node_support.NodeDiagnostics`): STALE before
the first truth or when the last one is older than :data:`STALE_AFTER_S` of the node's
clock, ERROR once the step is past the pre-drawn noise samples (the node then publishes
no usable measurement), OK otherwise.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Generic, TypeVar

from agas_common.conventions import QOS_LOCKSTEP, TOPIC_TRUTH
from agas_common.health import age_s, Health, Level, values_of
from agas_common.node_support import NodeDiagnostics, stamp_to_ns, SubscriberGate
from agas_common.units import NS_PER_S
from agas_msgs.msg import PlantState
from rclpy.node import Node

MsgT = TypeVar('MsgT')

STALE_AFTER_S = 3.0
"""A sensor whose last truth is older than this (node clock) reports STALE, s."""


class LockstepSensorNode(Node, ABC, Generic[MsgT]):
    """A node publishing one sensor message per truth step (see the module docstring).

    Subclasses call :meth:`_start_lockstep` once their emulator is built and implement
    :meth:`_message`.
    """

    def _start_lockstep(self, msg_type: type[MsgT], topic: str,
                        wait_for_subscribers: int, *, task: str = 'sensor',
                        n_samples: int | None = None) -> None:
        """Create the output publisher, its gate, the truth subscription and the diagnostics.

        ``task`` names the diagnostic status; ``n_samples`` is the count of drawn noise
        samples (None: unlimited).
        """
        self._pub = self.create_publisher(msg_type, topic, QOS_LOCKSTEP)
        self._gate = SubscriberGate(self._pub, wait_for_subscribers)
        self.create_subscription(PlantState, TOPIC_TRUTH, self._on_truth, QOS_LOCKSTEP)
        self._last: tuple[int, MsgT] | None = None
        self._last_truth_s: float | None = None
        self._n_samples = n_samples
        self._diagnostics = NodeDiagnostics(self, task, f'{task} emulator', self._health)

    def _on_truth(self, truth: PlantState) -> None:
        """Publish the message of truth step k (the cached one if k was seen already)."""
        if truth.landed or not self._gate.is_open:
            return  # before the gate opens the plant re-sends the step
        k = int(truth.step)
        self._last_truth_s = stamp_to_ns(truth.header.stamp) / NS_PER_S
        if self._last is None or self._last[0] != k:
            self._last = (k, self._message(k, truth))
        self._pub.publish(self._last[1])

    def _health(self) -> Health:
        """Report the /diagnostics status (see the module docstring)."""
        step = self._last[0] if self._last is not None else -1
        now_s = self.get_clock().now().nanoseconds / NS_PER_S
        truth_age_s = age_s(now_s, self._last_truth_s)
        values = values_of(step=step, truth_age_s=truth_age_s,
                           samples=self._n_samples if self._n_samples is not None else 'n/a')
        if self._last_truth_s is None:
            return Health(Level.STALE, 'no truth received yet', values)
        if truth_age_s > STALE_AFTER_S:
            return Health(Level.STALE, f'no truth for {truth_age_s:.1f} s', values)
        if self._n_samples is not None and step >= self._n_samples:
            return Health(Level.ERROR, f'step {step} is past the {self._n_samples} drawn '
                          'samples: no usable measurement', values)
        return Health(Level.OK, f'publishing step {step}', values)

    @abstractmethod
    def _message(self, k: int, truth: PlantState) -> MsgT:
        """Build the sensor message of step ``k`` from its truth."""
