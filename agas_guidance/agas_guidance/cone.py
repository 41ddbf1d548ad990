"""Tolerance cone around the planned trajectory (Dellicker et al. 2001, Fig. 6).

The paper: "A tolerance cone is established about the planned trajectory (Fig. 6)
starting at 600 ft (183 m) at the beginning of the trajectory and gradually decreasing
to 60 ft (18.3 m) at ground level."  It gives no law for "gradually"; we take the
radius linear in altitude, which is what the name *cone* and the figure show:

    r(h) = r_ground + (r_top - r_ground) * clip(h / h_release, 0, 1)

with ``h`` the current height above the target ground and ``h_release`` the planned
release height (the start of the trajectory).  Above the release height the radius is
held at the top radius, below the ground at the ground radius.
"""

from __future__ import annotations

from agas_common.units import FT_TO_M
import numpy as np
from numpy.typing import ArrayLike, NDArray

TOP_RADIUS_M = 600.0 * FT_TO_M
"""Cone radius at the start of the trajectory: 600 ft = 182.88 m (paper, Fig. 6)."""

GROUND_RADIUS_M = 60.0 * FT_TO_M
"""Cone radius at ground level: 60 ft = 18.288 m (paper, Fig. 6)."""


def cone_radius_m(
    altitude_m: ArrayLike,
    release_altitude_m: ArrayLike,
    top_radius_m: float = TOP_RADIUS_M,
    ground_radius_m: float = GROUND_RADIUS_M,
) -> NDArray[np.float64]:
    """Radius of the tolerance cone at the given heights.

    Args:
        altitude_m: current height above the target ground level (ENU up), m; shape (N,)
            or anything broadcastable with ``release_altitude_m``.
        release_altitude_m: planned release height of each drop (the top of the cone), m.
            A non-positive release height gives a degenerate cone: the top radius above
            the ground, the ground radius at or below it.
        top_radius_m: radius at (and above) the release height, m.
        ground_radius_m: radius at (and below) ground level, m.

    Returns:
        The cone radius, m, broadcast shape of the inputs.  NaN where an input is NaN.

    """
    altitude = np.asarray(altitude_m, dtype=np.float64)
    release = np.asarray(release_altitude_m, dtype=np.float64)
    altitude, release = np.broadcast_arrays(altitude, release)
    with np.errstate(divide='ignore', invalid='ignore'):
        fraction = np.where(
            release > 0.0,
            altitude / np.where(release > 0.0, release, 1.0),
            np.where(altitude > 0.0, 1.0, 0.0),
        )
    # Keep NaN from either input; np.clip propagates NaN.
    fraction = np.where(np.isnan(altitude) | np.isnan(release), np.nan, fraction)
    fraction = np.clip(fraction, 0.0, 1.0)
    return ground_radius_m + (top_radius_m - ground_radius_m) * fraction
