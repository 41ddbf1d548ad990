"""Benchmark: 1,000 C-9 drops stepped together against drops stepped one at a time.

Each drop falls from 1000 m AGL in its own random wind with its own turn rate,
under a riser command that changes every 1-s control period (about 20 % of the
risers released, as a stand-in for the guidance law). The one-at-a-time figure
is timed on a subset and scaled per drop. Prints its figures; not a test.

Run: ``PYTHONPATH=agas_sim_plant python benchmarks/bench_plant.py [n_batch] [n_single]``
"""

from __future__ import annotations

import sys
import time

from agas_sim_plant.canopy import C9
from agas_sim_plant.dynamics import draw_turn_rate_deg_s
from agas_sim_plant.plant import Plant
from agas_sim_plant.wind import random_profiles, WindProfile
import numpy as np

CONTROL_PERIOD_S = 1.0
RELEASE_ALTITUDE_M = 1000.0


def _scenario(n: int) -> tuple[WindProfile, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(20010905)
    wind = random_profiles(rng, n)
    start = np.column_stack([np.zeros(n), np.zeros(n), np.full(n, RELEASE_ALTITUDE_M)])
    heading = rng.uniform(0.0, 360.0, n)
    rate = draw_turn_rate_deg_s(rng, n)
    commands = rng.random((400, n, 4)) < 0.2
    return wind, start, heading, rate, commands


def _fly(plant: Plant, commands: np.ndarray) -> int:
    k = 0
    while not plant.all_landed:
        plant.step(commands[k], CONTROL_PERIOD_S)
        k += 1
    return k


def main(n_batch: int = 1000, n_single: int = 20) -> None:
    """Time the batch and the one-at-a-time paths and print per-drop figures."""
    wind, start, heading, rate, commands = _scenario(n_batch)
    # Warm-up: numba's import and its cached machine code load on the first step.
    _fly(Plant(C9, wind.row(0), start[:1], heading[:1], rate[:1]), commands[:, :1])

    began = time.perf_counter()
    batch = Plant(C9, wind, start, heading, rate)
    periods = _fly(batch, commands)
    batch_s = time.perf_counter() - began

    began = time.perf_counter()
    for i in range(n_single):
        alone = Plant(C9, wind.row(i), start[i:i + 1], heading[i:i + 1], rate[i:i + 1])
        _fly(alone, commands[:, i:i + 1])
        assert np.array_equal(alone.state.landing_enu_m[0], batch.state.landing_enu_m[i])
    single_s = time.perf_counter() - began

    per_batch_ms = 1e3 * batch_s / n_batch
    per_single_ms = 1e3 * single_s / n_single
    steps = int(round(batch.state.landing_t_s.max() / batch.dt_s))
    print(f'C-9 from {RELEASE_ALTITUDE_M:.0f} m AGL, dt = {batch.dt_s} s, '
          f'{periods} control periods, up to {steps} RK4 steps per drop')
    print(f'batch of {n_batch}: {batch_s:.3f} s total, {per_batch_ms:.3f} ms per drop')
    print(f'one at a time ({n_single} drops): {single_s:.3f} s, {per_single_ms:.3f} ms per drop '
          '(landings identical to the batch)')
    print(f'speed-up per drop: {per_single_ms / per_batch_ms:.0f}x (goal >= 50x)')


if __name__ == '__main__':
    main(*(int(arg) for arg in sys.argv[1:3]))
