"""Sounding files: a wind profile on file, as a forecast gives it.

Plain text, one level per line::

    # any comment; '#' starts a comment anywhere on a line, blank lines are skipped
    # altitude_m  speed_m_s  direction_from_deg  [east_m_s  north_m_s]
    0.0     3.5    270.0
    100.0   4.2    275.5

Columns are separated by whitespace and/or commas. Columns 1-3 are required:
altitude AGL [m], strictly increasing, within :data:`SOUNDING_ALTITUDE_RANGE_M`; wind
speed [m/s], >= 0 and at most :data:`MAX_WIND_SPEED_M_S`; direction-from [deg] in
[0, 360]. Columns 4-5 are optional (every data line has 3 or every line has 5): the
wind-to east and north components [m/s] as held in memory. ``write_sounding`` writes
them (with ``repr``, the shortest string that round-trips a float64) so that
``load_sounding(write_sounding(p))`` returns ``p`` bit for bit, which the
speed/direction pair alone cannot guarantee (the trigonometric conversion loses the last
bit). When present, columns 4-5 are the wind used, and they must agree with columns 2-3
within 1e-6 m/s. At least two levels are required; the file is UTF-8 text of at most
:data:`MAX_SOUNDING_BYTES`. A malformed file raises :class:`SoundingError` naming the
file, the line and what is wrong.
"""

from __future__ import annotations

import math
from pathlib import Path
import re

from agas_sim_plant.wind.profiles import (
    direction_from_deg_of,
    wind_enu_from_speed_direction,
    WindProfile,
)
import numpy as np

__all__ = ['MAX_SOUNDING_BYTES', 'MAX_WIND_SPEED_M_S', 'SOUNDING_ALTITUDE_RANGE_M',
           'SoundingError', 'load_sounding', 'write_sounding']


class SoundingError(ValueError):
    """A sounding file is malformed; the message names the file and line."""


MAX_SOUNDING_BYTES = 16 * 1024 * 1024
"""Largest sounding file read, bytes (a forecast of 100,000 levels is ~5 MB). Judgment."""
MAX_WIND_SPEED_M_S = 150.0
"""Fastest wind a sounding may give, m/s: above the strongest jet-stream winds measured
(about 110 m/s). Judgment: a faster value is a unit or file error, not a forecast."""
SOUNDING_ALTITUDE_RANGE_M = (-1000.0, 40000.0)
"""Heights above the target's ground a sounding level may have, m. Judgment."""

_SEPARATORS = re.compile(r'[,\s]+')
_COLUMN_NAMES = ('altitude_m', 'speed_m_s', 'direction_from_deg', 'east_m_s', 'north_m_s')
_COMPONENT_TOLERANCE_M_S = 1e-6


def load_sounding(path: str | Path) -> WindProfile:
    """Read a sounding file (format in the module docstring).

    Args:
        path: File to read.

    Returns:
        One-row (N = 1) profile.

    Raises:
        SoundingError: If a value is non-numeric or non-finite, a line has the
            wrong number of columns, an altitude does not increase, a speed is
            negative, a direction is outside [0, 360], columns 4-5 disagree
            with columns 2-3, or there are fewer than 2 levels.
        OSError: If the file cannot be read.

    """
    path = Path(path)
    levels: list[list[float]] = []
    n_columns: int | None = None
    first_data_line = 0
    last_line = 0
    with path.open('rb') as binary:
        data = binary.read(MAX_SOUNDING_BYTES + 1)
    if len(data) > MAX_SOUNDING_BYTES:
        raise SoundingError(f'{path}: larger than {MAX_SOUNDING_BYTES} bytes; not a sounding')
    try:
        lines = data.decode('utf-8').splitlines()
    except UnicodeDecodeError as error:
        raise SoundingError(f'{path}: not a text file (byte {error.start} is not UTF-8)'
                            ) from None
    for line_number, raw in enumerate(lines, start=1):
        last_line = line_number
        text = raw.split('#', 1)[0].strip()
        if not text:
            continue
        where = f'{path}:{line_number}'
        fields = [f for f in _SEPARATORS.split(text) if f]
        if n_columns is None:
            if len(fields) not in (3, 5):
                raise SoundingError(
                    f'{where}: expected 3 columns (altitude_m speed_m_s direction_from_deg) '
                    f'or 5 (plus east_m_s north_m_s), found {len(fields)}')
            n_columns = len(fields)
            first_data_line = line_number
        elif len(fields) != n_columns:
            raise SoundingError(f'{where}: expected {n_columns} columns like line '
                                f'{first_data_line}, found {len(fields)}')
        values: list[float] = []
        for column, text_value in enumerate(fields):
            try:
                value = float(text_value)
            except ValueError:
                raise SoundingError(f'{where}: non-numeric value {text_value!r} in column '
                                    f'{column + 1} ({_COLUMN_NAMES[column]})') from None
            if not math.isfinite(value):
                raise SoundingError(f'{where}: non-finite value {text_value!r} in column '
                                    f'{column + 1} ({_COLUMN_NAMES[column]})')
            values.append(value)
        altitude, speed, direction = values[:3]
        if levels and not altitude > levels[-1][0]:
            raise SoundingError(f'{where}: altitude {altitude!r} m is not above the previous '
                                f'level ({levels[-1][0]!r} m); altitudes must increase')
        low_m, high_m = SOUNDING_ALTITUDE_RANGE_M
        if not low_m <= altitude <= high_m:
            raise SoundingError(f'{where}: altitude {altitude!r} m outside [{low_m:g}, '
                                f'{high_m:g}] m above the ground')
        if speed < 0.0:
            raise SoundingError(f'{where}: negative speed {speed!r} m/s')
        if speed > MAX_WIND_SPEED_M_S:
            raise SoundingError(f'{where}: speed {speed!r} m/s above '
                                f'{MAX_WIND_SPEED_M_S:g} m/s (not a wind)')
        if not 0.0 <= direction <= 360.0:
            raise SoundingError(f'{where}: direction {direction!r} deg outside [0, 360]')
        if n_columns == 5:
            expected = wind_enu_from_speed_direction(speed, direction)
            mismatch_m_s = math.hypot(values[3] - expected[0], values[4] - expected[1])
            if mismatch_m_s > _COMPONENT_TOLERANCE_M_S:
                raise SoundingError(
                    f'{where}: east/north ({values[3]!r}, {values[4]!r}) m/s disagree with '
                    f'speed {speed!r} m/s from {direction!r} deg by {mismatch_m_s:.3g} m/s')
        levels.append(values)
    if len(levels) < 2:
        raise SoundingError(f'{path}:{last_line}: end of file after {len(levels)} level(s); '
                            'a sounding needs at least 2')
    table = np.asarray(levels, dtype=np.float64)
    if n_columns == 5:
        wind = table[:, 3:5]
    else:
        wind = wind_enu_from_speed_direction(table[:, 1], table[:, 2])
    return WindProfile(table[:, 0], wind[np.newaxis])


def write_sounding(path: str | Path, profile: WindProfile, row: int = 0,
                   comment: str = '') -> None:
    """Write one row of a profile as a sounding file (5-column form).

    Args:
        path: File to (over)write.
        profile: Profile to write from.
        row: Which row (drop) of the profile.
        comment: Free text for the header; each of its lines becomes a ``#``
            comment line.

    Raises:
        IndexError: If ``row`` is out of range.
        OSError: If the file cannot be written.

    """
    if not -profile.n_drops <= row < profile.n_drops:
        raise IndexError(f'row {row} out of range for a profile of {profile.n_drops} rows')
    wind = profile.wind_enu_m_s[row]
    speed, direction = direction_from_deg_of(wind)
    lines = ['# AGAS wind sounding']
    lines += [f'# {text}'.rstrip() for text in comment.splitlines()]
    lines += [
        '# altitude_m: height above ground level [m]; speed_m_s: wind speed [m/s];',
        '# direction_from_deg: direction the wind blows FROM [deg clockwise from north];',
        '# east_m_s north_m_s: wind-to components [m/s], exact (they are what is loaded)',
        '# altitude_m speed_m_s direction_from_deg east_m_s north_m_s',
    ]
    for k in range(profile.n_levels):
        values = (profile.altitude_m[k], speed[k], direction[k], wind[k, 0], wind[k, 1])
        lines.append(' '.join(repr(float(v)) for v in values))
    Path(path).write_text('\n'.join(lines) + '\n', encoding='utf-8')
