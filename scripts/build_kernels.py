"""Build the hot loops ahead of time (numba.pycc), unless the current sources are built.

Run by scripts/setup.sh; see agas_common/agas_common/aot.py. Prints one line per kernel.
Exit 1 when a build fails (studies would still run, with numba at run time).
"""

from __future__ import annotations

import sys
import time
from typing import Any, Callable


def main() -> int:
    """Build every kernel whose current source has no module yet."""
    from agas_common import aot
    from agas_guidance import flight_phase, planner
    from agas_sensors import distributions, geodesy, gps
    from agas_sim_plant import stepping

    kernels: list[tuple[str, Callable[..., Any], Callable[[], str]]] = [
        ('plant stepping kernel', stepping._advance_kernel, stepping.build_ahead_of_time),
        ('GPS filter loop', gps._filter_kernel, gps.build_ahead_of_time),
        ('erfc loop', distributions._erfc_loop, distributions.build_ahead_of_time),
        ('ENU to geodetic loop', geodesy._local_to_geodetic_kernel,
         lambda: geodesy.build_ahead_of_time()[0]),
        ('geodetic to ENU loop', geodesy._geodetic_to_local_kernel,
         lambda: geodesy.build_ahead_of_time()[1]),
        ('plan position look-up', planner._position_kernel, planner.build_ahead_of_time),
        ('flight phase step', flight_phase._phase_kernel, flight_phase.build_ahead_of_time)]
    failed = False
    for label, kernel, build in kernels:
        if aot.load(kernel) is not None:
            print(f'{label}: built ({aot.module_name(kernel)})')
            continue
        start = time.perf_counter()
        try:
            path = build()
        except Exception as error:  # noqa: BLE001 - report and go on with the others
            print(f'{label}: build FAILED: {type(error).__name__}: {error}', file=sys.stderr)
            failed = True
            continue
        print(f'{label}: built {path} in {time.perf_counter() - start:.1f} s')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
