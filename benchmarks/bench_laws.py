"""Acceptance benchmark of the wind_hold law against the paper's (prints its figures).

Acceptance: under the paper's conditions (default ScenarioConfig, gas budget
enforced), 600 paired drops for each of seeds 1, 2 and 3: the new law's CEP <= 50 m and
no drop over 25 inputs. Prints, per seed, the paired table of the reference law, the
other laws (``--also``, default wind_ipp) and the law under test (CEP with its 95 %
bootstrap CI, mean and p90 miss, inputs mean / max), and the law under test's figures by
forecast-age bin and by SA on / off; then PASS / FAIL per criterion. Not a test (no
timing is asserted); the wall time of each law's drops is printed.

wind_hold's defaults were calibrated on seeds 11 and 12 (``--seeds 11 12 --runs 200``);
seeds 1, 2 and 3 are its validation. Run:

    source scripts/env.sh && python benchmarks/bench_laws.py [--runs 600] [--seeds 1 2 3]
"""

from __future__ import annotations

import argparse

from agas_sim_plant.actuators import GAS_BUDGET_INPUTS
from agas_tools.compare import format_table, run_comparison
import numpy as np

CEP_GOAL_M = 50.0
"""The paper's design goal: 50 m CEP."""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--runs', type=int, default=600)
    parser.add_argument('--seeds', type=int, nargs='+', default=[1, 2, 3])
    parser.add_argument('--law', default='wind_hold', help='the law under test')
    parser.add_argument('--reference', default='paper', help='the reference law')
    parser.add_argument('--also', nargs='*', default=['wind_ipp'],
                        help='other laws flown on the same drops (table only)')
    args = parser.parse_args()
    verdicts: list[tuple[int, bool, bool, float, int]] = []
    for seed in args.seeds:
        others = [law for law in args.also if law not in (args.reference, args.law)]
        comparison = run_comparison([args.reference, *others, args.law], args.runs, seed,
                                    enforce_budget=True)
        summary = comparison.summary()
        print(f'\n## seed {seed}\n')
        print('\n'.join(format_table(summary)))
        print(f'\n{args.law} by subset: drops, CEP (95 % CI), mean, p90 miss [m], inputs mean/max')
        for name, part in summary['breakdown'].items():
            f = part.get(args.law)
            if not f:
                continue
            print(f'  {name:12} {f["drops"]:4d}  {f["cep_m"]:6.1f} ({f["cep_ci95_m"][0]:5.1f}, '
                  f'{f["cep_ci95_m"][1]:5.1f})  {f["mean_miss_m"]:6.1f}  {f["miss_p90_m"]:6.1f}'
                  f'  {f["inputs_mean"]:4.1f}/{f["inputs_max"]}')
        for law in comparison.laws:
            print(f'  wall {law}: {comparison.wall_s[law]:.1f} s for {args.runs} drops')
        result = comparison.results[args.law]
        cep = float(np.median(result.miss_m))
        most = int(result.inputs_used.max())
        verdicts.append((seed, cep <= CEP_GOAL_M, most <= GAS_BUDGET_INPUTS, cep, most))
    print('\n## acceptance\n')
    for seed, cep_ok, budget_ok, cep, most in verdicts:
        print(f'seed {seed}: CEP {cep:.1f} m <= {CEP_GOAL_M:g} m: {"PASS" if cep_ok else "FAIL"};'
              f' max inputs {most} <= {GAS_BUDGET_INPUTS}: {"PASS" if budget_ok else "FAIL"}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
