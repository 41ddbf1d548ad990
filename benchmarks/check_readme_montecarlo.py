"""Recompute the README's Monte Carlo tables and fail when a number has drifted.

    python benchmarks/check_readme_montecarlo.py                 # headline table (~20 s)
    python benchmarks/check_readme_montecarlo.py --sensitivity   # + forecast-age and
                                                                 #   sensitivity tables (~3 min)

Every checked cell of README.md is recomputed with the code of this checkout (600 drops,
seed 1, as the README says) and compared as the text the README prints. Prints each cell
as ``ok`` or ``DRIFT`` with both values; exit code 0 when all agree, 1 otherwise.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[1]
RUNS, SEED = 600, 1


def readme_row(text: str, label: str) -> list[str]:
    """Return the cells of the README table row whose first cell is ``label``."""
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if line.startswith('|') and cells[0] == label:
            return cells
    raise SystemExit(f'README.md has no table row {label!r}')


def headline() -> list[tuple[str, int, str]]:
    """Recompute the headline table: (row label, column, text) per cell."""
    from agas_guidance.guidance_law import GuidanceParams
    from agas_tools.montecarlo import run_study

    s = run_study(RUNS, SEED, record_tracks=0).summary()
    b = run_study(RUNS, SEED, guidance=GuidanceParams(enforce_budget=True),
                  record_tracks=0).summary()
    return [
        ('CEP (median radial miss)', 2, f'{s["cep_m"]:.1f} m'),
        ('mean horizontal miss', 2, f'{s["mean_miss_m"]:.1f} m'),
        ('control inputs per drop, mean / max', 2,
         f'{s["inputs_mean"]:.1f} / {s["inputs_max"]}'),
        ('uncontrolled CEP (same drops, control off)', 2, f'{s["uncontrolled_cep_m"]:.1f} m'),
        ('gas budget (25 inputs) enforced', 2,
         f'no (`--enforce-budget`: CEP {b["cep_m"]:.1f} m, max {b["inputs_max"]})'),
    ]


def tables() -> list[tuple[str, int, str]]:
    """Recompute the forecast-age and sensitivity rows, the latter with agas sweep's code."""
    from agas_guidance.study_config import StudyConfig
    from agas_tools.sweep import run_sweep, Vary

    out = []
    variations: dict[str, dict[str, Any]] = {
        'default (forecast age uniform 0-6 h)': {},
        '`{"forecast_age_max_h": 1.0}`': {'forecast_age_max_h': 1.0},
        '`{"forecast_age_max_h": 0.0}` (perfect forecast but GPS/compass/release errors)':
            {'forecast_age_max_h': 0.0},
        '`{"sa_on_probability": 0.0}` (SA off on every drop)': {'sa_on_probability': 0.0},
        '`{"canopy": "g12"}` (64 ft G-12, 1000 kg)': {'canopy': 'g12'},
    }
    from agas_tools.montecarlo import run_study
    for label, data in variations.items():
        study = StudyConfig().with_overrides(data)
        s = run_study(RUNS, SEED, config=study.scenario, models=study.models,
                      record_tracks=0).summary()
        out += [(label, 1, f'{s["cep_m"]:.1f} m'), (label, 2, f'{s["mean_miss_m"]:.1f} m'),
                (label, 3, f'{s["inputs_mean"]:.1f} / {s["inputs_max"]}'),
                (label, 4, f'{s["uncontrolled_cep_m"]:.1f} m')]
    bases, growths = (1.0, 2.0, 3.0), (0.25, 0.5, 0.75, 1.0)
    cells = run_sweep(StudyConfig(), [
        Vary('wind.forecast_error_growth_m_s_per_h', growths),
        Vary('wind.forecast_error_rms_m_s', bases)], RUNS, SEED)
    for cell in cells:
        growth = cell.values['wind.forecast_error_growth_m_s_per_h']
        base = cell.values['wind.forecast_error_rms_m_s']
        f = cell.figures
        out.append((f'{growth} m/s/h', 1 + bases.index(base),
                    f'{f["cep_m"]:.1f} ({f["cep_ci_low_m"]:.1f}-{f["cep_ci_high_m"]:.1f})'))
    return out


def main(argv: list[str] | None = None) -> int:
    """Check the README; return 0 when every cell agrees."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sensitivity', action='store_true',
                        help='also the forecast-age and sensitivity tables (~3 min)')
    args = parser.parse_args(argv)
    text = (ROOT / 'README.md').read_text()
    checks: list[Callable[[], list[tuple[str, int, str]]]] = [headline]
    if args.sensitivity:
        checks.append(tables)
    drift = 0
    for check in checks:
        for label, column, value in check():
            shown = readme_row(text, label)[column]
            ok = shown == value
            drift += not ok
            print(f'{"ok   " if ok else "DRIFT"} {label} [{column}]: README {shown!r}, '
                  f'computed {value!r}')
    print('README numbers agree with the code' if not drift else
          f'{drift} README number(s) drifted from the code')
    return 1 if drift else 0


if __name__ == '__main__':
    sys.exit(main())
