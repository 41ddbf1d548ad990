"""The wind profile: wind against altitude for N drops, looked up by the plant and the planner.

Conventions
-----------
* Altitudes are heights above the target's ground level (AGL) [m].
* Internal wind vectors are **wind-to** velocities ``wind_enu_m_s`` = (east,
  north) [m/s]: the velocity of the air mass over the ground.
* A meteorological direction is **direction-from** (degrees clockwise from
  north, the direction the wind blows *from*), so a north wind (direction 0)
  blows toward the south: ``east = -speed sin(dir)``, ``north = -speed cos(dir)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import functools
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['FloatArray', 'LookupTables', 'WindProfile', 'direction_from_deg_of',
           'wind_enu_from_speed_direction']

FloatArray = NDArray[np.float64]


def wind_enu_from_speed_direction(speed_m_s: ArrayLike,
                                  direction_from_deg: ArrayLike) -> FloatArray:
    """Wind-to ENU vector from a meteorological speed and direction-from.

    Args:
        speed_m_s: Wind speed [m/s], any shape ``S``.
        direction_from_deg: Direction the wind blows from [deg, clockwise from
            north], broadcastable against ``speed_m_s``.

    Returns:
        Shape ``S + (2,)``: (east, north) wind-to velocity [m/s].

    """
    speed = np.asarray(speed_m_s, dtype=np.float64)
    direction_rad = np.radians(np.asarray(direction_from_deg, dtype=np.float64))
    return np.stack([-speed * np.sin(direction_rad), -speed * np.cos(direction_rad)], axis=-1)


def direction_from_deg_of(wind_enu_m_s: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Meteorological speed and direction-from of wind-to ENU vectors.

    Args:
        wind_enu_m_s: Shape ``S + (2,)``, (east, north) wind-to velocity [m/s].

    Returns:
        ``(speed_m_s, direction_from_deg)``, each shape ``S``; the direction is
        in [0, 360) degrees clockwise from north, 0 for a calm.

    """
    wind = np.asarray(wind_enu_m_s, dtype=np.float64)
    east, north = wind[..., 0], wind[..., 1]
    speed = np.hypot(east, north)
    direction = np.mod(np.degrees(np.arctan2(-east, -north)), 360.0)
    direction = np.where(direction >= 360.0, 0.0, direction)
    return speed, np.where(speed > 0.0, direction, 0.0)


class LookupTables(NamedTuple):
    """A :class:`WindProfile`'s look-up tables, the arrays flat by (drop, level).

    Attributes:
        east: Wind east at each level [m/s].
        north: Wind north at each level [m/s].
        east_slope: Slope of the segment from each level to the next, per metre (0 at
            the top level, so a look-up clipped to the top returns the top value).
        north_slope: As ``east_slope``, north.
        inv_uniform_step_per_m: 1 / level spacing on a uniform grid, else 0.
        row_base: Shape (N,): flat index of each drop's first level.
    """

    east: FloatArray
    north: FloatArray
    east_slope: FloatArray
    north_slope: FloatArray
    inv_uniform_step_per_m: float
    row_base: NDArray[np.intp]


@dataclass(frozen=True, eq=False)
class WindProfile:
    """Wind against altitude for N drops on a common altitude grid.

    Both arrays are stored as read-only float64 copies. Between levels the
    wind is interpolated linearly; outside the grid it is held at the end
    values.

    Attributes:
        altitude_m: Shape (K,), K >= 2, strictly increasing heights above
            ground level [m].
        wind_enu_m_s: Shape (N, K, 2): wind-to velocity (east, north) [m/s] of
            drop ``i`` at ``altitude_m[k]``.

    """

    altitude_m: FloatArray
    wind_enu_m_s: FloatArray

    def __post_init__(self) -> None:
        """Validate and freeze the arrays, and precompute per-segment slopes.

        Raises:
            ValueError: On a wrong shape, fewer than 2 levels, non-increasing
                altitudes or non-finite values.

        """
        altitude = np.array(self.altitude_m, dtype=np.float64)
        wind = np.array(self.wind_enu_m_s, dtype=np.float64)
        if altitude.ndim != 1 or altitude.size < 2:
            raise ValueError(f'altitude_m must have shape (K,) with K >= 2, got {altitude.shape}')
        if wind.ndim != 3 or wind.shape[1:] != (altitude.size, 2) or wind.shape[0] < 1:
            raise ValueError('wind_enu_m_s must have shape (N, K, 2) with K = '
                             f'{altitude.size}, got {wind.shape}')
        if not (np.all(np.isfinite(altitude)) and np.all(np.isfinite(wind))):
            raise ValueError('wind profile values must be finite')
        if not np.all(np.diff(altitude) > 0.0):
            raise ValueError('altitude_m must be strictly increasing')
        altitude.setflags(write=False)
        wind.setflags(write=False)
        object.__setattr__(self, 'altitude_m', altitude)
        object.__setattr__(self, 'wind_enu_m_s', wind)

    @functools.cached_property
    def tables(self) -> LookupTables:
        """Return the look-up tables, computed at the first look-up.

        A drop's own profile in a study is only stacked, so it never needs them.
        """
        altitude, wind = self.altitude_m, self.wind_enu_m_s
        step = np.diff(altitude)
        east = np.ascontiguousarray(wind[:, :, 0]).ravel()
        north = np.ascontiguousarray(wind[:, :, 1]).ravel()
        # Slope of segment k (from level k to k+1) per metre; the last level's
        # slope is 0 so that a lookup clipped to the top returns the top value.
        east_slope = np.zeros((wind.shape[0], altitude.size))
        north_slope = np.zeros((wind.shape[0], altitude.size))
        east_slope[:, :-1] = np.diff(wind[:, :, 0], axis=1) / step
        north_slope[:, :-1] = np.diff(wind[:, :, 1], axis=1) / step
        # On a uniform grid (the Monte Carlo default) the level index is one
        # multiplication instead of a binary search.
        uniform = altitude[0] + step[0] * np.arange(altitude.size)
        inv_uniform_step = 1.0 / step[0] if np.array_equal(uniform, altitude) else 0.0
        return LookupTables(east, north, east_slope.ravel(), north_slope.ravel(),
                            inv_uniform_step, altitude.size * np.arange(wind.shape[0]))

    @property
    def n_drops(self) -> int:
        """Return the number of profiles N (rows)."""
        return int(self.wind_enu_m_s.shape[0])

    @property
    def n_levels(self) -> int:
        """Return the number of altitude levels K."""
        return int(self.altitude_m.size)

    def components_at(self, altitude_m: ArrayLike,
                      rows: NDArray[np.intp] | None = None) -> tuple[FloatArray, FloatArray]:
        """Interpolated wind components, the plant's hot path.

        Args:
            altitude_m: Shape (M,): height above ground level [m] of each query.
            rows: Shape (M,): the profile row of each query. ``None`` means row
                ``i`` for query ``i`` (M = N), or row 0 for all when N = 1.

        Returns:
            ``(east_m_s, north_m_s)``, each shape (M,): wind-to components.

        Raises:
            ValueError: If ``rows`` is None, N > 1 and M != N.

        """
        h = np.asarray(altitude_m, dtype=np.float64)
        if rows is None:
            if self.n_drops == 1:
                row_base: NDArray[np.intp] | int = 0
            elif h.shape == (self.n_drops,):
                row_base = self.tables.row_base
            else:
                raise ValueError(f'{h.size} altitudes for a profile with {self.n_drops} rows; '
                                 'pass rows= or one altitude per row')
        else:
            row_base = self.n_levels * np.asarray(rows, dtype=np.intp)
        return self._lookup(h, row_base)

    def _lookup(self, h: FloatArray,
                row_base: NDArray[np.intp] | int) -> tuple[FloatArray, FloatArray]:
        """Interpolate at heights ``h`` in the rows starting at flat index ``row_base``.

        Args:
            h: Shape (M,): heights above ground level [m].
            row_base: Shape (M,) or scalar: ``K * row`` for each query.

        Returns:
            ``(east_m_s, north_m_s)``, each shape (M,).

        """
        grid, tables = self.altitude_m, self.tables
        clipped = np.minimum(np.maximum(h, grid[0]), grid[-1])
        if tables.inv_uniform_step_per_m:
            # clipped >= grid[0], so the cast is a floor; a node may round to
            # the level below, where the segment's line gives the same value.
            level = ((clipped - grid[0]) * tables.inv_uniform_step_per_m).astype(np.intp)
        else:
            level = np.searchsorted(grid, clipped, side='right') - 1
        level = np.minimum(level, grid.size - 2)
        offset_m = clipped - grid[level]
        flat = level + row_base
        east = tables.east[flat] + offset_m * tables.east_slope[flat]
        north = tables.north[flat] + offset_m * tables.north_slope[flat]
        return east, north

    def at(self, altitude_m: ArrayLike) -> FloatArray:
        """Wind at one altitude per drop, linearly interpolated.

        Args:
            altitude_m: Shape (N,): height above ground level [m] of each drop
                (any length M when the profile has a single row, which is then
                used for every query). Outside the grid the end values hold.

        Returns:
            Shape (N, 2): wind-to (east, north) [m/s].

        """
        h = np.atleast_1d(np.asarray(altitude_m, dtype=np.float64))
        east, north = self.components_at(h)
        return np.stack([east, north], axis=-1)

    def row(self, i: int) -> WindProfile:
        """Profile of drop ``i`` alone (N = 1).

        Args:
            i: Row index (negative indices count from the end).

        Returns:
            A one-row profile on the same altitude grid.

        Raises:
            IndexError: If ``i`` is out of range.

        """
        index = range(self.n_drops)[i]
        return WindProfile(self.altitude_m, self.wind_enu_m_s[index:index + 1])

    @classmethod
    def stack(cls, profiles: Sequence[WindProfile]) -> WindProfile:
        """Concatenate profiles on the same altitude grid into one N-row profile.

        Args:
            profiles: Non-empty sequence of profiles sharing ``altitude_m``
                exactly.

        Returns:
            Profile whose rows are the rows of ``profiles`` in order.

        Raises:
            ValueError: If the sequence is empty or the grids differ.

        """
        if not profiles:
            raise ValueError('stack needs at least one profile')
        grid = profiles[0].altitude_m
        for k, profile in enumerate(profiles):
            if not np.array_equal(profile.altitude_m, grid):
                raise ValueError(f'profile {k} is on a different altitude grid than profile 0')
        return cls(grid, np.concatenate([p.wind_enu_m_s for p in profiles], axis=0))
