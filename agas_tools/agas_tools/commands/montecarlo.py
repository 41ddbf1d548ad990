"""``agas montecarlo``: an accuracy study of many drops, with the uncontrolled baseline."""

from __future__ import annotations

import argparse
from pathlib import Path
from agas_tools.commands.common import add_force_option, add_study_options, check_output
from agas_tools.commands.common import check_runs, StageBars, study_from_args
from agas_tools.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``montecarlo`` subcommand."""
    parser = sub.add_parser(
        'montecarlo', help='Monte Carlo accuracy study (CEP, inputs) with plots',
        description='Fly N drops controlled and the same N uncontrolled (vectorized numpy '
                    'engine) and write DIR/summary.json, DIR/drops.csv and PNG plots.')
    parser.add_argument('--runs', type=int, default=600, help='number of drops (default 600)')
    parser.add_argument('--seed', type=int, default=1, help='master seed (default 1)')
    parser.add_argument('--out', type=Path, required=True, metavar='DIR',
                        help='output directory')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    add_force_option(parser, 'the results in --out')
    add_study_options(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``agas montecarlo``."""
    from agas_tools.montecarlo import PAPER_RESULTS, run_study, write_outputs

    check_runs(args.runs)
    check_output(args.out, '--out', force=args.force, directory=True)
    progress = StageBars(not args.no_progress, width=12)

    try:
        config = study_from_args(args)
        study = run_study(args.runs, args.seed, controller=config.law.law,
                          law_params=config.law.law_params, config=config.scenario,
                          guidance=config.guidance, progress=progress, models=config.models)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    finally:
        progress.close()
    files = write_outputs(study, args.out)
    s = study.summary()
    print(f'{s["runs"]} drops, seed {s["seed"]}, law {s["law"]} ({s["law_version"]}), budget '
          f'{"enforced" if s["budget_enforced"] else "not enforced"}, {s["wall_s"]:.1f} s wall')
    print(f'{"":22}{"ours":>10}{"paper":>10}')
    print(f'{"CEP [m]":22}{s["cep_m"]:10.1f}{PAPER_RESULTS["cep_m"]:10.1f}')
    print(f'{"mean miss [m]":22}{s["mean_miss_m"]:10.1f}{PAPER_RESULTS["mean_miss_m"]:10.1f}')
    print(f'{"inputs mean":22}{s["inputs_mean"]:10.1f}{PAPER_RESULTS["inputs_mean"]:10d}')
    print(f'{"inputs max":22}{s["inputs_max"]:10d}{PAPER_RESULTS["inputs_max"]:10d}')
    print(f'{"uncontrolled CEP [m]":22}{s["uncontrolled_cep_m"]:10.1f}{"n/a":>10}')
    for path in files:
        print(f'wrote {path}')
    return 0
