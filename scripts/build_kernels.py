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
    from agas_guidance import flight_phase, planner
    from agas_sensors import distributions, geodesy, gps
    from agas_sim_plant import stepping
    from agas_sim_plant.wind import generators

    kernels: list[tuple[str, Callable[[], Any], Callable[[], Any]]] = [
        ('plant stepping kernel', stepping._ahead_of_time, stepping.build_ahead_of_time),
        ('GPS filter loop', gps._ahead_of_time, gps.build_ahead_of_time),
        ('erfc loop', distributions._ahead_of_time, distributions.build_ahead_of_time),
        ('geodesy loops',
         lambda: (geodesy._ahead_of_time(geodesy._local_to_geodetic_kernel)
                  and geodesy._ahead_of_time(geodesy._geodetic_to_local_kernel)),
         geodesy.build_ahead_of_time),
        ('plan position look-up', planner._position_ahead_of_time, planner.build_ahead_of_time),
        ('flight phase step', flight_phase._phase_ahead_of_time,
         flight_phase.build_ahead_of_time),
        ('wind recursion', generators._recursion_ahead_of_time, generators.build_ahead_of_time)]
    failed = False
    for label, loaded, build in kernels:
        if loaded() is not None:
            print(f'{label}: built already')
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
