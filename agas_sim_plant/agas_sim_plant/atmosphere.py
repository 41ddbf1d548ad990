"""ISA air density for the plant, from the ``ambiance`` package, made cheap.

The paper (Dellicker et al. 2001) takes the density for eqs. (16)-(19) from a
standard atmosphere; its flight test had no measured density. We use the ICAO
1993 / ISO 2533 standard atmosphere as implemented by ``ambiance.Atmosphere``.

Why a table: ``ambiance.Atmosphere(h).density`` costs tens of microseconds per
call even for a handful of heights (it loops over its eight layers), and the
plant needs the density four times per RK4 step for every drop. At import this
module evaluates ambiance once on a uniform grid of *geopotential* height
(5 m spacing, -5010 m to 80000 m, covering the whole range ambiance accepts) and
afterwards interpolates linearly. The grid is uniform in geopotential height
because ambiance's layer boundaries (0, 11, 20, 32, 47, 51, 71 km) are at whole
geopotential kilometres, so every kink of the density curve falls on a grid
node and linear interpolation never straddles one. The interpolation error is
then below 1e-7 relative everywhere (second derivative of density over the
5 m cell); ``tests/core/test_plant_atmosphere.py`` checks 1e-6 against
ambiance and the published ISA values.

Heights outside ambiance's valid range (-5004 m to 81020 m geometric) are
clipped to it, so the returned density is constant beyond the ends.

ambiance imports ``scipy.optimize`` at its top, for two inverse look-ups (height from
pressure or density) this module never makes; loading it costs a third of a second, more
than the rest of a one-drop run's imports. :func:`_import_ambiance` therefore hands
ambiance a stand-in module that imports the real ``scipy.optimize`` on its first attribute
access (only while ambiance is imported: everyone else gets the real module).
"""

from __future__ import annotations

import importlib
import sys
from types import ModuleType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    'GROUND_MSL_MAX_M',
    'GROUND_MSL_MIN_M',
    'MAX_ALTITUDE_MSL_M',
    'MIN_ALTITUDE_MSL_M',
    'air_density_kg_m3',
    'air_density_exact_kg_m3',
]


class _DeferredModule(ModuleType):
    """A stand-in for a module, imported for real on its first attribute access."""

    def __getattr__(self, attribute: str) -> Any:
        """Return the attribute of the real module (imported now)."""
        if sys.modules.get(self.__name__) is self:  # still standing in: not importable yet
            raise AttributeError(attribute)
        return getattr(importlib.import_module(self.__name__), attribute)


def _import_ambiance() -> ModuleType:
    """Import ambiance without executing ``scipy.optimize`` (unless it is loaded already)."""
    if 'scipy.optimize' in sys.modules or 'ambiance' in sys.modules:
        return importlib.import_module('ambiance')
    stand_in = _DeferredModule('scipy.optimize')
    sys.modules['scipy.optimize'] = stand_in
    try:
        return importlib.import_module('ambiance')
    finally:
        if sys.modules.get('scipy.optimize') is stand_in:
            del sys.modules['scipy.optimize']


ambiance = _import_ambiance()
_CONST = ambiance.CONST

#: Nominal Earth radius used by ambiance to convert geometric to geopotential height [m].
_EARTH_RADIUS_M: float = float(_CONST.r)

#: Lowest geometric height ambiance accepts [m above mean sea level].
MIN_ALTITUDE_MSL_M: float = float(_CONST.h_min)

#: Highest geometric height ambiance accepts [m above mean sea level].
MAX_ALTITUDE_MSL_M: float = float(_CONST.h_max)

#: Lowest and highest ground elevation a drop zone may have [m above mean sea level]:
#: the shore of the Dead Sea (-430 m) and the top of Everest (8849 m), rounded out.
GROUND_MSL_MIN_M: float = -500.0
GROUND_MSL_MAX_M: float = 9000.0

#: Geopotential grid spacing of the density table [m].
_TABLE_STEP_M: float = 5.0

# Table span in geopotential height [m]: whole cells covering the geopotential
# heights of ambiance's geometric limits (-5007.9 m and 79999.3 m).
_GEOPOTENTIAL_MIN_M: float = _TABLE_STEP_M * float(np.floor(
    _EARTH_RADIUS_M * MIN_ALTITUDE_MSL_M / (_EARTH_RADIUS_M + MIN_ALTITUDE_MSL_M) / _TABLE_STEP_M))
_GEOPOTENTIAL_MAX_M: float = _TABLE_STEP_M * float(np.ceil(
    _EARTH_RADIUS_M * MAX_ALTITUDE_MSL_M / (_EARTH_RADIUS_M + MAX_ALTITUDE_MSL_M) / _TABLE_STEP_M))


def _geometric_from_geopotential_m(geopotential_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Geometric height [m] of a geopotential height [m] (ambiance's Earth radius)."""
    return _EARTH_RADIUS_M * geopotential_m / (_EARTH_RADIUS_M - geopotential_m)


def _build_table() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Evaluate ambiance on the uniform geopotential grid.

    ambiance starts each layer from a tabulated base pressure, so its density
    jumps by up to ~4e-6 relative at a layer boundary. Each cell is therefore
    fitted to two points strictly inside it, 1 mm from either end, and no cell
    mixes two layers (a node's own value would fall on either side of the
    boundary depending on the rounding of the height conversions).

    Returns:
        ``(density_kg_m3, slope_kg_m3_per_cell)``, both shape (K,): the value at
        the start of each cell of the line through the two inner points, and
        its change across the cell (last entry 0, so the last node is flat).

    """
    inset_m = 1e-3
    n_nodes = int(round((_GEOPOTENTIAL_MAX_M - _GEOPOTENTIAL_MIN_M) / _TABLE_STEP_M)) + 1
    start_m = _GEOPOTENTIAL_MIN_M + _TABLE_STEP_M * np.arange(n_nodes - 1, dtype=np.float64)
    inner_m = np.concatenate([start_m + inset_m, start_m + (_TABLE_STEP_M - inset_m)])
    inner = np.asarray(
        ambiance.Atmosphere(_geometric_from_geopotential_m(inner_m), check_bounds=False).density,
        dtype=np.float64)
    low, high = inner[:n_nodes - 1], inner[n_nodes - 1:]
    per_m = (high - low) / (_TABLE_STEP_M - 2.0 * inset_m)
    density = np.empty(n_nodes, dtype=np.float64)
    slope = np.zeros(n_nodes, dtype=np.float64)
    density[:-1] = low - inset_m * per_m
    slope[:-1] = per_m * _TABLE_STEP_M
    density[-1] = density[-2] + slope[-2]
    return density, slope


_DENSITY_TABLE_KG_M3, _DENSITY_SLOPE_KG_M3 = _build_table()
_LAST_CELL: int = _DENSITY_TABLE_KG_M3.size - 2
_INV_STEP_PER_M: float = 1.0 / _TABLE_STEP_M


def air_density_kg_m3(altitude_msl_m: ArrayLike) -> NDArray[np.float64]:
    """ISA air density at a geometric altitude, by table interpolation.

    Args:
        altitude_msl_m: Geometric altitude above mean sea level [m], any shape
            (scalar or array). Clipped to ambiance's valid range
            [-5004, 81020] m.

    Returns:
        Air density [kg/m^3], same shape as ``altitude_msl_m`` (a 0-d array for
        a scalar input). Agrees with ``ambiance.Atmosphere(h).density`` to
        better than 1e-6 relative.

    """
    h = np.clip(np.asarray(altitude_msl_m, dtype=np.float64), MIN_ALTITUDE_MSL_M,
                MAX_ALTITUDE_MSL_M)
    geopotential_m = _EARTH_RADIUS_M * h / (_EARTH_RADIUS_M + h)
    cell = (geopotential_m - _GEOPOTENTIAL_MIN_M) * _INV_STEP_PER_M
    # The table starts below the geopotential height of MIN_ALTITUDE_MSL_M, so
    # cell > 0 and the cast is a floor.
    index = np.minimum(cell.astype(np.intp), _LAST_CELL)
    frac = cell - index
    return np.asarray(_DENSITY_TABLE_KG_M3[index] + frac * _DENSITY_SLOPE_KG_M3[index])


def air_density_exact_kg_m3(altitude_msl_m: ArrayLike) -> NDArray[np.float64]:
    """ISA air density straight from ambiance (slow; for checks and one-off use).

    Args:
        altitude_msl_m: Geometric altitude above mean sea level [m], any shape;
            clipped to [-5004, 81020] m.

    Returns:
        Air density [kg/m^3], same shape as the input.

    """
    h = np.clip(np.asarray(altitude_msl_m, dtype=np.float64), MIN_ALTITUDE_MSL_M,
                MAX_ALTITUDE_MSL_M)
    return np.asarray(ambiance.Atmosphere(h.ravel()).density,
                      dtype=np.float64).reshape(h.shape)
