"""Benchmark: 600 Monte Carlo drops vectorized vs one at a time (prints its figures).

Goal: 600 drops in under 10 s wall on the 2-core machine. Run:
    source scripts/env.sh && python benchmarks/bench_montecarlo.py [--runs 600] [--single 20]
"""

from __future__ import annotations

import argparse
import time

from agas_guidance.batch import plan_scenarios, simulate_drops
from agas_guidance.scenario import draw_scenario, drop_seeds
import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--runs', type=int, default=600)
    parser.add_argument('--single', type=int, default=20,
                        help='drops flown one at a time to estimate the per-drop cost')
    args = parser.parse_args()
    scenarios = [draw_scenario(s) for s in drop_seeds(1, args.runs)]

    t0 = time.perf_counter()
    plan = plan_scenarios(scenarios)
    t_plan = time.perf_counter() - t0
    t0 = time.perf_counter()
    result = simulate_drops(scenarios, plan=plan)
    t_fly = time.perf_counter() - t0
    t_total = t_plan + t_fly

    t0 = time.perf_counter()
    singles = [simulate_drops([s]) for s in scenarios[:args.single]]
    t_single = (time.perf_counter() - t0) / args.single
    same = all(np.array_equal(r.landing_en_m[0], result.landing_en_m[i])
               for i, r in enumerate(singles))

    print(f'{args.runs} drops vectorized: {t_total:.2f} s wall '
          f'(plans {t_plan:.2f} s, closed loop {t_fly:.2f} s), '
          f'{1e3 * t_total / args.runs:.2f} ms per drop')
    print(f'one drop at a time ({args.single} timed): {t_single:.3f} s per drop -> '
          f'{t_single * args.runs:.0f} s for {args.runs} drops')
    print(f'speed-up {t_single * args.runs / t_total:.0f}x; single-drop landings identical '
          f'to their batch rows: {same}')
    print(f'goal: {args.runs} drops < 10 s -> {"met" if t_total < 10 else "NOT met"}')


if __name__ == '__main__':
    main()
