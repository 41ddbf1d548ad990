"""Canopy parameter files and descents in stages (drogue or freefall, then the main).

A canopy file gives D0, the mass and either C_D0 or a measured descent rate at a
stated density (C_D0 = 2 m g / (rho v^2 S0), the steady balance of
``CanopyParams.steady_descent_speed_m_s``). A staged descent is planned with the same
plant; a one-stage descent is the classic plan, to the bit.
"""

from __future__ import annotations

from pathlib import Path

from agas_guidance.descent import (
    Descent,
    DescentFileError,
    DescentStage,
    load_descent_file,
)
from agas_guidance.planner import make_plans, make_staged_plans, Plan
from agas_sim_plant.atmosphere import air_density_kg_m3
from agas_sim_plant.canopy import (
    C9,
    canopy_from_mapping,
    CanopyFileError,
    G12,
    load_canopy,
    load_canopy_file,
)
from agas_sim_plant.wind import WindProfile
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

WIND = WindProfile(np.array([0.0, 1000.0, 3000.0, 6000.0]),
                   np.array([[[3.0, 1.0], [6.0, 2.0], [10.0, 0.0], [15.0, -3.0]]]))
"""A forecast up to 6 km: wind-to east, turning and strengthening with height."""

DROGUE = {'name': 'drogue', 'nominal_diameter_m': 2.0, 'descent_rate_m_s': 30.0,
          'at_air_density_kg_m3': 1.225, 'suspended_mass_kg': 137.0}
"""A drogue that brings the C-9's 137 kg down at 30 m/s at sea level (ISA 1.225 kg/m^3)."""


def test_canopy_from_measured_descent_rate_reproduces_it() -> None:
    """A file stating a descent rate at a density flies exactly that rate at that density."""
    canopy = canopy_from_mapping(DROGUE, 'drogue.yaml')
    assert_allclose(canopy.steady_descent_speed_m_s(1.225), 30.0, rtol=1e-12)
    assert canopy.name == 'drogue' and canopy.apparent_mass_factor == 1.0


def test_c9_written_as_a_file_is_the_c9() -> None:
    """The C-9 set as a file (D0, C_D0, mass) equals the built-in set, number for number."""
    canopy = canopy_from_mapping({'name': 'c9', 'nominal_diameter_m': C9.nominal_diameter_m,
                                  'drag_coefficient': 0.73, 'suspended_mass_kg': 137.0}, 'x')
    assert canopy == C9


def test_c9_from_its_descent_rate_at_1000_m_msl() -> None:
    """The C-9's 7.61 m/s at 1000 m MSL (ISA) gives back its C_D0 of 0.73 (canopy.py)."""
    rate_m_s = float(C9.steady_descent_speed_m_s(air_density_kg_m3(1000.0)))
    canopy = canopy_from_mapping({'nominal_diameter_m': C9.nominal_diameter_m,
                                  'descent_rate_m_s': rate_m_s, 'at_altitude_msl_m': 1000.0,
                                  'suspended_mass_kg': 137.0}, 'c9_measured.yaml')
    assert rate_m_s == pytest.approx(7.61, abs=0.005)
    assert canopy.drag_coefficient == pytest.approx(0.73, rel=1e-12)
    assert canopy.name == 'c9_measured'


@pytest.mark.parametrize('change, key', [
    ({'nominal_diameter_m': None}, 'nominal_diameter_m'),
    ({'suspended_mass_kg': -1.0}, 'suspended_mass_kg'),
    ({'descent_rate_m_s': 'fast'}, 'descent_rate_m_s'),
    ({'drag_coefficient': 0.8}, 'descent_rate_m_s'),
    ({'at_altitude_msl_m': 100.0}, 'at_air_density_kg_m3'),
    ({'at_air_density_kg_m3': None}, 'at_air_density_kg_m3'),
    ({'diameter': 3.0}, 'diameter'),
    ({'apparent_mass_factor': -0.5}, 'apparent_mass_factor'),
    ({'name': ''}, 'name'),
])
def test_bad_canopy_file_names_the_key(change: dict, key: str) -> None:
    """Each malformed canopy is refused with one line naming the file and the key."""
    data = {**DROGUE, **change}
    data = {k: v for k, v in data.items() if v is not None}
    with pytest.raises(CanopyFileError, match=f"drogue.yaml: .*'{key}'") as info:
        canopy_from_mapping(data, 'drogue.yaml')
    assert '\n' not in str(info.value)


def test_canopy_file_json_and_yaml_and_names(tmp_path: Path) -> None:
    """A canopy is a name or a YAML / JSON file; an unreadable one is one line."""
    (tmp_path / 'd.json').write_text('{"nominal_diameter_m": 2.0, "drag_coefficient": 0.8, '
                                     '"suspended_mass_kg": 137}')
    (tmp_path / 'bad.yaml').write_text('nominal_diameter_m: [1,\n')
    assert load_canopy_file(tmp_path / 'd.json').name == 'd'
    assert load_canopy('G-12') is G12
    assert load_canopy(str(tmp_path / 'd.json')).drag_coefficient == 0.8
    with pytest.raises(CanopyFileError, match='not valid YAML'):
        load_canopy_file(tmp_path / 'bad.yaml')
    with pytest.raises(ValueError, match='neither a canopy name'):
        load_canopy(str(tmp_path / 'missing.yaml'))


@pytest.mark.parametrize('canopy', [C9, G12])
def test_single_stage_descent_is_the_classic_plan_to_the_bit(canopy) -> None:
    """A one-stage descent plans exactly what make_plans does (the defaults unchanged)."""
    staged = make_staged_plans(Descent.single(canopy), WIND, [1200.0, 900.0])
    classic = make_plans(canopy, WIND, [1200.0, 900.0])
    for name in ('altitude_m', 't_s', 'east_m', 'north_m', 'carp_en_m', 'release_altitude_m'):
        assert_array_equal(getattr(staged, name), getattr(classic, name))


def descent_rate_between_m_s(plan: Plan, upper_m: float, lower_m: float) -> float:
    """Mean planned descent rate between two heights of a one-row plan."""
    altitude, t_s = plan.altitude_m[0], plan.t_s[0]
    t_upper = np.interp(upper_m, altitude[::-1], t_s[::-1])
    t_lower = np.interp(lower_m, altitude[::-1], t_s[::-1])
    return (upper_m - lower_m) / (t_lower - t_upper)


def test_drogue_then_main_descends_at_each_canopys_rate() -> None:
    """Exit at 5500 m on a 30 m/s drogue, main at 280 m: each stage at its own rate.

    Above the main activation height the plan falls at the drogue's rate for the local
    density (faster high up); below it, after the opening transient, at the C-9's.
    """
    descent = Descent((DescentStage(canopy_from_mapping(DROGUE, 'd'), 280.0),
                       DescentStage(C9)))
    plan = make_staged_plans(descent, WIND, [5500.0], ground_msl_m=150.0)
    drogue = descent.stages[0].canopy
    rho_3000 = air_density_kg_m3(3150.0)
    assert descent_rate_between_m_s(plan, 3010.0, 2990.0) == pytest.approx(
        float(drogue.steady_descent_speed_m_s(rho_3000)), rel=0.01)
    assert descent_rate_between_m_s(plan, 150.0, 50.0) == pytest.approx(
        float(C9.steady_descent_speed_m_s(air_density_kg_m3(250.0))), rel=0.01)
    assert plan.release_altitude_m[0] == 5500.0
    assert (plan.east_m[0, -1], plan.north_m[0, -1], plan.altitude_m[0, -1]) == (0.0, 0.0, 0.0)
    assert_array_equal([plan.east_m[0, 0], plan.north_m[0, 0]], plan.carp_en_m[0])
    assert descent.main is C9 and descent.main_activation_altitude_m == 280.0
    assert descent.name == 'drogue>c9'


def test_staged_rows_are_bit_identical_to_single_rows() -> None:
    """Row i of a staged batch equals the staged plan of drop i alone."""
    descent = Descent((DescentStage(canopy_from_mapping(DROGUE, 'd'), 300.0), DescentStage(C9)))
    batch = make_staged_plans(descent, WIND, [5500.0, 2000.0])
    alone = make_staged_plans(descent, WIND, [2000.0])
    for name in ('altitude_m', 't_s', 'east_m', 'north_m', 'carp_en_m'):
        assert_array_equal(getattr(batch.row(1), name), getattr(alone, name))


def test_release_below_main_activation_is_refused() -> None:
    """A release below the main activation height cannot be planned (one line)."""
    descent = Descent((DescentStage(canopy_from_mapping(DROGUE, 'd'), 300.0), DescentStage(C9)))
    with pytest.raises(ValueError, match='not above the first stage'):
        make_staged_plans(descent, WIND, [250.0])


def test_descent_file_with_relative_canopy_file(tmp_path: Path) -> None:
    """A descent file names canopy files relative to itself, names, or inline mappings."""
    (tmp_path / 'drogue.yaml').write_text(
        'nominal_diameter_m: 2.0\ndescent_rate_m_s: 30\nat_air_density_kg_m3: 1.225\n'
        'suspended_mass_kg: 137\n')
    (tmp_path / 'descent.yaml').write_text(
        'stages:\n  - canopy: drogue.yaml\n    until_altitude_m: 280\n  - canopy: c9\n')
    descent = load_descent_file(tmp_path / 'descent.yaml')
    assert [s.canopy.name for s in descent.stages] == ['drogue', 'c9']
    assert descent.stages[0].until_altitude_m == 280.0


@pytest.mark.parametrize('text, key', [
    ('stage: []\n', 'stages'),
    ('stages: []\n', 'stages'),
    ('stages:\n  - canopy: c9\n  - canopy: g12\n', 'until_altitude_m'),
    ('stages:\n  - canopy: c9\n    until_altitude_m: 300\n', 'until_altitude_m'),
    ('stages:\n  - canopy: c9\n    until_altitude_m: -3\n  - canopy: c9\n', 'until_altitude_m'),
    ('stages:\n  - canopy: nope\n    until_altitude_m: 300\n  - canopy: c9\n', 'canopy'),
    (('stages:\n  - canopy: {nominal_diameter_m: 2}\n    until_altitude_m: 300\n'
      '  - canopy: c9\n'), 'suspended_mass_kg'),
    ('stages:\n  - canopy: c9\n    until: 300\n  - canopy: c9\n', 'until'),
])
def test_bad_descent_file_names_the_key(tmp_path: Path, text: str, key: str) -> None:
    """Each malformed descent file is refused with one line naming the key."""
    path = tmp_path / 'descent.yaml'
    path.write_text(text)
    with pytest.raises(DescentFileError, match=f"'{key}'") as info:
        load_descent_file(path)
    assert '\n' not in str(info.value)


def test_stage_heights_must_decrease() -> None:
    """A lower stage cannot open above the one before it."""
    with pytest.raises(ValueError, match='stage 0'):
        Descent((DescentStage(C9, 300.0), DescentStage(C9, 400.0), DescentStage(C9)))
