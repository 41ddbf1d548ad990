"""Unit constants and the whole-step check, defined once for cores and nodes alike (no rclpy)."""

from __future__ import annotations

import math

FT_TO_M = 0.3048
"""One international foot in metres (exact): the paper's feet are quoted, then converted."""

NS_PER_S = 1_000_000_000
"""Nanoseconds per second: stamps are integer nanoseconds (``t_k = k * period_ns``)."""

WHOLE_STEP_TOLERANCE = 1e-9
"""Relative tolerance of :func:`whole_steps`: float periods (0.05, 0.2) are not exact."""


def whole_steps(duration_s: float, step_s: float) -> int | None:
    """Return ``n`` if ``duration_s`` is ``n`` whole steps of ``step_s``, else None.

    The one check that a period is a whole number of another (the control period of
    ``dt_s``, a GPS period of the control period): ``duration_s / step_s`` within
    :data:`WHOLE_STEP_TOLERANCE` (relative, at least absolute) of an integer ``n >= 0``.
    """
    if not (step_s > 0.0 and duration_s >= 0.0) or not math.isfinite(duration_s / step_s):
        return None
    ratio = duration_s / step_s
    n = round(ratio)
    if abs(ratio - n) > WHOLE_STEP_TOLERANCE * max(1.0, ratio):
        return None
    return int(n)
