"""Times of a bag: header stamps in seconds, log times for people to read."""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Any

WALL_CLOCK_MIN_NS = 946_684_800 * 1_000_000_000
"""2000-01-01 UTC: earlier times are sim time (seconds since release)."""


def format_time(ns: int, sim_suffix: str = ' (sim time)') -> str:
    """Format a log time or stamp: seconds for sim time, a UTC date and time otherwise."""
    if ns < WALL_CLOCK_MIN_NS:
        return f'{ns / 1_000_000_000:.3f} s{sim_suffix}'
    moment = datetime.fromtimestamp(ns / 1_000_000_000, tz=timezone.utc)
    return moment.strftime('%Y-%m-%d %H:%M:%S.%f')[:-3] + ' UTC'


def stamp_s(stamp: Any) -> float:
    """Convert a builtin_interfaces/Time to seconds."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9
