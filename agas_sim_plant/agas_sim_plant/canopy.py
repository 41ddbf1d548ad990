"""Canopy parameter sets for the point-mass model: C-9 (flight tests) and G-12 (target).

Every number is sourced in a comment next to it. "Paper" is Dellicker, Benney &
Brown, "Guidance and Control for Flat-Circular Parachutes", J. Aircraft 38(5),
2001 (numbers collected in ``shared/REFERENCE.md``); "Knacke" is T. W. Knacke,
*Parachute Recovery Systems Design Manual*, Para Publishing, 1992, Table 5-1
(solid textile parachutes): a flat circular canopy has a drag coefficient
C_D0 = 0.75-0.80 on its nominal area S0 = pi D0^2 / 4 and an inflated (profile)
diameter Dp = 0.67-0.70 D0.

Mass
----
``suspended_mass_kg`` is the whole falling mass m of eq. (16): payload, its
container, the AGAS hardware (actuators, gas, electronics) and the canopy. The
paper gives a single figure per system (C-9: 300 lb = 137 kg "payload" with the
half-scale container; G-12: payloads up to 2200 lb = 1000 kg) and no breakdown,
so that figure is taken as the all-up mass. The buoyancy of the system and the
drag of the payload are neglected (Knacke section 4.5: the load's drag is small
beside the canopy's).

C-9 drag coefficient and descent rate
-------------------------------------
The steady descent rate is ``v = sqrt(2 m g / (rho C_D0 S0))``. With m = 137 kg
and S0 = 57.21 m^2, the paper's "approximately 25 ft/s (7.6 m/s)" needs
C_D0 = 0.728 at 1000 m above mean sea level in the ISA (rho = 1.1117 kg/m^3),
or 0.660 at sea level. We state the descent rate at **1000 m MSL** (the flight
tests were over Yuma, ground about 100-300 m MSL, so 1000 m MSL is a
representative mid-descent density) and take **C_D0 = 0.73**, 3 % below
Knacke's 0.75-0.80 band: for this canopy and mass the measured descent rate is
the stronger evidence. The result: 7.61 m/s at 1000 m MSL, 7.25 m/s at sea
level (``tests/core/test_plant_dynamics.py`` checks both). The G-12 is "of
similar construction" (paper), so it gets the same C_D0: 8.57 m/s at sea level
with 1000 kg.

Apparent mass (paper eqs. 3-4) and the choice made
--------------------------------------------------
The paper prints ``alpha33 = (4/3) pi (Dp/2)^3``, a volume. To be a mass it
needs the air density, and we use ``alpha33 = rho (4/3) pi (Dp/2)^3`` with the
local ISA density, ``alpha11 = alpha22 = alpha33 / 2`` (eq. 4). For the C-9
(Dp = 0.67 x 8.53 m = 5.72 m, volume 97.9 m^3) at sea level alpha33 = 119.9 kg
and alpha11 = 60.0 kg, against m = 137 kg: the term is large, so it is kept
(``apparent_mass_factor = 1``), as the paper intends ("included in the weight
are the effects of apparent mass"). It does not change any steady state (the
descent rate, the glide ratio); it sets the transients: the time constant of
the horizontal airspeed after a force change is (m + alpha11) v / (m g) =
1.1 s for the C-9 (0.8 s without apparent mass), that of the descent rate
(m + alpha33) v / (2 m g) = 0.7 s. ``apparent_mass_factor = 0`` removes it
for a sensitivity study. For the G-12 (Dp = 13.1 m) alpha33 = 1432 kg at sea
level, more than the 1000 kg payload.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
import math
import os
from pathlib import Path

from agas_common.units import FT_TO_M
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['C9', 'CANOPIES', 'G12', 'GRAVITY_M_S2', 'CanopyFileError', 'CanopyParams',
           'canopy_from_mapping', 'get_canopy', 'load_canopy', 'load_canopy_file']

#: Standard gravity [m/s^2] (ISO 2533, the value ambiance uses).
GRAVITY_M_S2: float = 9.80665


@dataclass(frozen=True)
class CanopyParams:
    """Point-mass parameters of one canopy-and-load system.

    Attributes:
        name: Short lower-case identifier (``'c9'``, ``'g12'``).
        nominal_diameter_m: Nominal (constructed) canopy diameter D0 [m].
        drag_coefficient: Drag coefficient C_D0 on the nominal area S0 [-].
        suspended_mass_kg: All-up falling mass m [kg]: payload, container,
            AGAS hardware and canopy (see the module docstring).
        profile_diameter_ratio: Inflated (profile) diameter over nominal
            diameter, Dp / D0 [-] (Knacke Table 5-1: 0.67-0.70).
        apparent_mass_factor: Multiplier on the apparent mass of eqs. (3)-(4)
            [-]; 1 applies them as documented, 0 removes them.

    """

    name: str
    nominal_diameter_m: float = field(metadata={'min': 0.1, 'max': 100.0})
    drag_coefficient: float = field(metadata={'min': 0.01, 'max': 5.0})
    suspended_mass_kg: float = field(metadata={'min': 0.1, 'max': 100000.0})
    profile_diameter_ratio: float = field(metadata={'min': 0.01, 'max': 2.0})
    apparent_mass_factor: float = field(default=1.0, metadata={'min': 0.0, 'max': 10.0})

    def __post_init__(self) -> None:
        """Reject non-physical values.

        Raises:
            ValueError: If a diameter, coefficient or mass is not positive and
                finite, or the apparent-mass factor is negative.

        """
        for field_name in ('nominal_diameter_m', 'drag_coefficient', 'suspended_mass_kg',
                           'profile_diameter_ratio'):
            value = getattr(self, field_name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f'CanopyParams.{field_name} must be positive, got {value!r}')
        if not (math.isfinite(self.apparent_mass_factor) and self.apparent_mass_factor >= 0.0):
            raise ValueError('CanopyParams.apparent_mass_factor must be >= 0, '
                             f'got {self.apparent_mass_factor!r}')

    @property
    def nominal_area_m2(self) -> float:
        """Nominal canopy area S0 = pi D0^2 / 4 [m^2]."""
        return math.pi * self.nominal_diameter_m ** 2 / 4.0

    @property
    def drag_area_m2(self) -> float:
        """Drag area C_D0 S0 [m^2] (the paper's C_D S)."""
        return self.drag_coefficient * self.nominal_area_m2

    @property
    def profile_diameter_m(self) -> float:
        """Inflated (profile) diameter Dp [m]."""
        return self.profile_diameter_ratio * self.nominal_diameter_m

    @property
    def apparent_volume_m3(self) -> float:
        """Return the volume printed as alpha33 in eq. (3), (4/3) pi (Dp/2)^3 [m^3]."""
        return 4.0 / 3.0 * math.pi * (self.profile_diameter_m / 2.0) ** 3

    @property
    def weight_n(self) -> float:
        """Weight m g [N]."""
        return self.suspended_mass_kg * GRAVITY_M_S2

    def apparent_mass_kg(self, air_density_kg_m3: ArrayLike) -> NDArray[np.float64]:
        """Apparent mass terms of eqs. (3)-(4), made masses with the air density.

        Args:
            air_density_kg_m3: Air density [kg/m^3], any shape ``S``.

        Returns:
            Shape ``S + (3,)``: ``[alpha11, alpha22, alpha33]`` [kg] along ENU
            east, north, up (the point-mass axes are aligned with the inertial
            axes, paper p. 3), with ``alpha33 = factor * rho (4/3) pi (Dp/2)^3``
            and ``alpha11 = alpha22 = alpha33 / 2``.

        """
        rho = np.asarray(air_density_kg_m3, dtype=np.float64)
        alpha33 = self.apparent_mass_factor * self.apparent_volume_m3 * rho
        return np.stack([0.5 * alpha33, 0.5 * alpha33, alpha33], axis=-1)

    def effective_mass_kg(self, air_density_kg_m3: ArrayLike) -> NDArray[np.float64]:
        """Diagonal of the mass matrix of eq. (16), m + alpha_ii.

        Args:
            air_density_kg_m3: Air density [kg/m^3], any shape ``S``.

        Returns:
            Shape ``S + (3,)``: ``[m + alpha11, m + alpha22, m + alpha33]`` [kg].

        """
        return self.suspended_mass_kg + self.apparent_mass_kg(air_density_kg_m3)

    def steady_descent_speed_m_s(self, air_density_kg_m3: ArrayLike,
                                 glide_ratio: ArrayLike = 0.0) -> NDArray[np.float64]:
        """Steady descent speed in still air, with a control glide ratio.

        In steady state the drag balances the weight vertically and the control
        force ``m g gamma`` horizontally: ``k V_T w = m g`` and ``k V_T u = m g
        gamma`` with ``k = rho C_D S / 2`` and ``V_T^2 = u^2 + w^2``, so
        ``u = gamma w`` and ``w = sqrt(m g / k) (1 + gamma^2)^(-1/4)``.

        Args:
            air_density_kg_m3: Air density [kg/m^3], any shape.
            glide_ratio: Horizontal over vertical airspeed gamma [-] (0 for an
                uncontrolled canopy), broadcastable against the density.

        Returns:
            Descent speed w [m/s, positive down], broadcast shape.

        """
        rho = np.asarray(air_density_kg_m3, dtype=np.float64)
        gamma = np.asarray(glide_ratio, dtype=np.float64)
        k = 0.5 * rho * self.drag_area_m2
        return np.sqrt(self.weight_n / k) * (1.0 + gamma * gamma) ** -0.25


#: C-9 with the half-scale container, the flight-test vehicle (paper, Flight-Test Overview).
C9 = CanopyParams(
    name='c9',
    # Paper: 28-ft (8.5 m) flat-circular parachute; 28 ft = 8.5344 m.
    nominal_diameter_m=28.0 * FT_TO_M,
    # Fitted to the paper's 25 ft/s at 1000 m MSL ISA (needs 0.728), rounded;
    # Knacke Table 5-1 gives 0.75-0.80 for flat circular canopies. See module docstring.
    drag_coefficient=0.73,
    # Paper: 300-lb (137 kg) payload with the half-scale container, taken as all-up mass.
    suspended_mass_kg=137.0,
    # Knacke Table 5-1: Dp/D0 = 0.67-0.70 for flat circular; lower end, as REFERENCE.md.
    profile_diameter_ratio=0.67,
)

#: G-12 with an A-22 container and the maximum load, the target system (paper, Introduction).
G12 = CanopyParams(
    name='g12',
    # Paper: 64-ft flat-circular parachute (it prints "17 m"; 64 ft = 19.5072 m).
    nominal_diameter_m=64.0 * FT_TO_M,
    # Same construction as the C-9 (paper, Control System), so the same C_D0.
    drag_coefficient=0.73,
    # Paper: payloads up to 2200 lb (1000 kg), taken as all-up mass.
    suspended_mass_kg=1000.0,
    # Knacke Table 5-1, as for the C-9.
    profile_diameter_ratio=0.67,
)

#: The parameter sets by name.
CANOPIES: dict[str, CanopyParams] = {C9.name: C9, G12.name: G12}


def get_canopy(name: str) -> CanopyParams:
    """Look a canopy parameter set up by name.

    Args:
        name: ``'c9'`` or ``'g12'`` (case-insensitive; ``'C-9'`` and ``'G-12'``
            are accepted too).

    Returns:
        The frozen parameter set.

    Raises:
        ValueError: If the name is not known; the message lists the valid names.

    """
    key = name.strip().lower().replace('-', '').replace('_', '')
    try:
        return CANOPIES[key]
    except KeyError:
        valid = ', '.join(repr(k) for k in sorted(CANOPIES))
        raise ValueError(f'unknown canopy {name!r}; valid names: {valid}') from None


class CanopyFileError(ValueError):
    """A canopy parameter file or mapping is malformed (the message names the key)."""


#: Keys of a canopy parameter file (see :func:`canopy_from_mapping`).
CANOPY_FILE_KEYS: tuple[str, ...] = (
    'name', 'nominal_diameter_m', 'drag_coefficient', 'descent_rate_m_s',
    'at_air_density_kg_m3', 'at_altitude_msl_m', 'suspended_mass_kg',
    'apparent_mass_factor', 'profile_diameter_ratio')

#: Profile diameter ratio Dp / D0 of a file that gives none (Knacke Table 5-1, as the C-9).
DEFAULT_PROFILE_DIAMETER_RATIO: float = 0.67


def canopy_from_mapping(data: object, source: str = 'canopy') -> CanopyParams:
    """Build a canopy parameter set from the mapping of a canopy file.

    Keys: ``nominal_diameter_m`` (D0, required), ``suspended_mass_kg`` (all-up mass,
    required), and either ``drag_coefficient`` (C_D0 on S0) or a measured steady descent
    rate ``descent_rate_m_s`` with the air density it was measured at,
    ``at_air_density_kg_m3`` or ``at_altitude_msl_m`` (ISA density there); then
    ``C_D0 = 2 m g / (rho v^2 S0)``. Optional: ``name`` (default ``source``'s stem),
    ``apparent_mass_factor`` (default 1), ``profile_diameter_ratio`` (default 0.67).

    Args:
        data: The parsed file (a mapping).
        source: What to name in errors (the file's path).

    Returns:
        The parameter set.

    Raises:
        CanopyFileError: One line naming the source and the key: an unknown or missing key, a
            value that is not a positive finite number, or both C_D0 and a descent rate.

    """
    if not isinstance(data, Mapping):
        raise CanopyFileError(f'{source}: a canopy must be a mapping of keys '
                              f'({", ".join(CANOPY_FILE_KEYS)}), got {type(data).__name__}')
    for key in data:
        if key not in CANOPY_FILE_KEYS:
            raise CanopyFileError(f'{source}: unknown key {key!r} (valid keys: '
                                  f'{", ".join(CANOPY_FILE_KEYS)})')

    def number(key: str, minimum_exclusive: float | None = 0.0) -> float | None:
        if key not in data:
            return None
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) \
                or (minimum_exclusive is not None and not value > minimum_exclusive):
            bound = '' if minimum_exclusive is None else f' > {minimum_exclusive:g}'
            raise CanopyFileError(f'{source}: key {key!r} must be a finite number{bound}, '
                                  f'got {value!r}')
        return float(value)

    def required(key: str) -> float:
        value = number(key)
        if value is None:
            raise CanopyFileError(f'{source}: key {key!r} is missing')
        return value

    diameter_m = required('nominal_diameter_m')
    mass_kg = required('suspended_mass_kg')
    drag = number('drag_coefficient')
    rate = number('descent_rate_m_s')
    density = number('at_air_density_kg_m3')
    altitude_msl = number('at_altitude_msl_m', None)
    if drag is not None and rate is not None:
        raise CanopyFileError(f"{source}: key 'descent_rate_m_s': give either "
                              'drag_coefficient or descent_rate_m_s, not both')
    if drag is None:
        if rate is None:
            raise CanopyFileError(f"{source}: key 'drag_coefficient' is missing (or give "
                                  'descent_rate_m_s with at_air_density_kg_m3)')
        if (density is None) == (altitude_msl is None):
            raise CanopyFileError(f"{source}: key 'at_air_density_kg_m3': a descent rate "
                                  'needs exactly one of at_air_density_kg_m3 and '
                                  'at_altitude_msl_m')
        if density is None:
            from agas_sim_plant.atmosphere import air_density_kg_m3
            assert altitude_msl is not None  # exactly one of the two, checked above
            density = float(air_density_kg_m3(altitude_msl))
        area_m2 = math.pi * diameter_m ** 2 / 4.0
        drag = 2.0 * mass_kg * GRAVITY_M_S2 / (density * rate * rate * area_m2)
    elif density is not None or altitude_msl is not None:
        key = 'at_air_density_kg_m3' if density is not None else 'at_altitude_msl_m'
        raise CanopyFileError(f'{source}: key {key!r} belongs to descent_rate_m_s, which '
                              'is not given')
    factor = number('apparent_mass_factor', None)
    if factor is not None and factor < 0.0:
        raise CanopyFileError(f"{source}: key 'apparent_mass_factor' must be >= 0, "
                              f'got {factor!r}')
    ratio = number('profile_diameter_ratio')
    name = data.get('name', Path(source).stem)
    if not isinstance(name, str) or not name.strip():
        raise CanopyFileError(f"{source}: key 'name' must be a non-empty string, "
                              f'got {name!r}')
    return CanopyParams(
        name=name.strip(), nominal_diameter_m=diameter_m, drag_coefficient=drag,
        suspended_mass_kg=mass_kg,
        profile_diameter_ratio=DEFAULT_PROFILE_DIAMETER_RATIO if ratio is None else ratio,
        apparent_mass_factor=1.0 if factor is None else factor)


def load_canopy_file(path: str | os.PathLike[str]) -> CanopyParams:
    """Read a canopy parameter file (YAML, or JSON, which YAML reads too).

    Raises:
        CanopyFileError: If the file cannot be read or parsed, or is malformed
            (see :func:`canopy_from_mapping`).

    """
    import yaml

    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as error:
        raise CanopyFileError(f'{path}: cannot read: {error.strerror}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        where = getattr(error, 'problem_mark', None)
        line = f' (line {where.line + 1})' if where is not None else ''
        raise CanopyFileError(f'{path}: not valid YAML or JSON{line}') from None
    return canopy_from_mapping(data, str(path))


def load_canopy(spec: str | os.PathLike[str]) -> CanopyParams:
    """Resolve a canopy given by name (``c9``, ``g12``) or by parameter file.

    Raises:
        ValueError: If it is neither a known name nor a readable, valid file (one line).

    """
    text = str(spec)
    key = text.strip().lower().replace('-', '').replace('_', '')
    if key in CANOPIES:
        return CANOPIES[key]
    if Path(text).is_file():
        return load_canopy_file(text)
    valid = ', '.join(repr(k) for k in sorted(CANOPIES))
    raise ValueError(f'unknown canopy {text!r}: neither a canopy name ({valid}) nor a '
                     'canopy parameter file')
