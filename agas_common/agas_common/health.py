"""Health of a node as ROS 2 diagnostics state it, without rclpy (pure data).

A node's health is a :class:`Health`: a :class:`Level` with the meaning the levels have in
``diagnostic_msgs/DiagnosticStatus`` (and in ``diagnostic_aggregator``, rqt_robot_monitor
and Foxglove's diagnostics panels), a one-line message and key-value pairs.
:class:`agas_common.node_support.NodeDiagnostics` publishes it on ``/diagnostics``.

Levels, as the nodes of this project use them:

* ``OK``: working as intended;
* ``WARN``: working, but degraded or about to stop (waiting for a plan, gas budget spent,
  one fix refused);
* ``ERROR``: not doing its job (no usable fix or heading, no samples left, a bad plan);
* ``STALE``: its input is missing or too old to say anything (nothing received yet, or
  nothing for longer than the timeout).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import enum
import math


class Level(enum.IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels (byte values of OK, WARN, ERROR, STALE)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Health:
    """One diagnostic status: level, one-line message and named values.

    Attributes:
        level: the :class:`Level`.
        message: what is the matter, one line ('' never: say 'ok').
        values: (key, value text) pairs, units in the keys (``fix_age_s``).
    """

    level: Level
    message: str
    values: tuple[tuple[str, str], ...] = field(default_factory=tuple)


def value_text(value: object) -> str:
    """Render a diagnostic value: floats with 3 decimals, NaN as 'nan', the rest as str."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return 'nan' if not math.isfinite(value) else f'{value:.3f}'
    return str(value)


def values_of(**values: object) -> tuple[tuple[str, str], ...]:
    """Keyword arguments as :attr:`Health.values` pairs, in the order given."""
    return tuple((key, value_text(value)) for key, value in values.items())


def age_s(now_s: float, then_s: float | None) -> float:
    """Seconds from ``then_s`` to ``now_s`` (NaN when there was no ``then``)."""
    return math.nan if then_s is None else float(now_s - then_s)
