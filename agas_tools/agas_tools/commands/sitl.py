"""``agas sitl``: fly one drop through the ROS 2 node graph (one process per node, or one)."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from agas_tools.commands.common import add_config_options, add_law_options, study_from_args


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sitl`` subcommand."""
    parser = subparsers.add_parser(
        'sitl', help='fly one drop through the node graph (plant, sensors, planner, guidance)',
        description='Fly drop SEED through the ROS 2 node graph in lockstep sim time, one '
                    'process per node (or all in this one: --compose) on a private ROS domain, '
                    'and report where it landed. '
                    'The node graph lands where `agas_guidance.batch.fly` lands the same '
                    'seed. Exit code 0 at touchdown, 1 if a node dies or the graph stalls.')
    parser.add_argument('--seed', type=int, required=True, help='drop seed (>= 0)')
    parser.add_argument('--record', type=Path, metavar='FILE.mcap',
                        help='record every stream of the graph to this MCAP bag')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace the --record file if it exists')
    parser.add_argument('--json', type=Path, metavar='FILE', dest='json_path',
                        help='write the result (landing point, miss, inputs, timing) as JSON')
    parser.add_argument('--rate', type=float, default=0.0, metavar='R',
                        help='sim seconds per wall second: 0 = as fast as possible '
                             '(default), 1 = real time')
    parser.add_argument('--timeout', type=float, default=30.0, metavar='S', dest='timeout_s',
                        help='fail if no new step arrives for S wall seconds (default 30; '
                             'start-up, until the first step, may take up to max(S, 60) s)')
    parser.add_argument('--gps-period', type=float, default=None, metavar='S',
                        dest='gps_period_s', help='time between GPS fixes, s: a whole '
                        'fraction of the 1 s control period, e.g. 0.2 for 5 Hz (default 1)')
    parser.add_argument('--compass-period', type=float, default=None, metavar='S',
                        dest='compass_period_s', help='time between compass samples, s; '
                        'each fix uses the latest (default 1)')
    parser.add_argument('--compose', action='store_true',
                        help='run every node in this one process on one executor, as a ROS 2 '
                             'component container does (faster start-up and drop); default: '
                             'one process per node')
    parser.add_argument('--run-dir', type=Path, metavar='DIR',
                        help='directory for the soundings, params files and node logs '
                             '(default: a new temporary directory)')
    add_law_options(parser)
    add_config_options(parser)
    parser.add_argument('--foxglove', action='store_true',
                        help='stream the graph live to a Foxglove WebSocket server (open '
                             'ws://127.0.0.1:PORT in Foxglove; --rate 1 to watch in real '
                             'time)')
    parser.add_argument('--foxglove-port', type=int, metavar='PORT',
                        help='port of the Foxglove server (default 8765; implies --foxglove)')
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate the arguments and hand over to the supervisor."""
    from agas_guidance.scenario import check_seed
    from agas_tools.sitl import run_sitl, SitlOptions

    try:
        seed = check_seed(args.seed)
        study = study_from_args(args)
    except ValueError as error:
        print(f'agas sitl: {error}', file=sys.stderr)
        return 2
    if not args.rate >= 0.0:
        print(f'agas sitl: --rate must be >= 0, got {args.rate}', file=sys.stderr)
        return 2
    if not args.timeout_s > 0.0:
        print(f'agas sitl: --timeout must be > 0, got {args.timeout_s}', file=sys.stderr)
        return 2
    if args.record is not None and args.record.exists() and not args.overwrite:
        print(f'agas sitl: {args.record} exists; remove it, choose another --record file or '
              'pass --overwrite', file=sys.stderr)
        return 2
    foxglove_port = None
    if args.foxglove or args.foxglove_port is not None:
        from agas_tools.foxglove_bridge import DEFAULT_PORT
        foxglove_port = DEFAULT_PORT if args.foxglove_port is None else args.foxglove_port
        if not 1 <= foxglove_port <= 65535:
            print(f'agas sitl: --foxglove-port must be in [1, 65535], got {foxglove_port}')
            return 2
    for path in (args.record, args.json_path):
        if path is not None and not path.resolve().parent.is_dir():
            print(f'agas sitl: directory of {path} does not exist', file=sys.stderr)
            return 2
    from agas_guidance.batch import sensor_periods
    from agas_guidance.scenario import ScenarioConfig
    try:
        sensor_periods(ScenarioConfig(), args.gps_period_s, args.compass_period_s)
    except ValueError as error:
        print(f'agas sitl: --gps-period / --compass-period: {error}')
        return 2
    return run_sitl(SitlOptions(seed=seed, run_dir=args.run_dir, record=args.record,
                                overwrite=args.overwrite, json_path=args.json_path,
                                rate=args.rate, timeout_s=args.timeout_s, config=study,
                                foxglove_port=foxglove_port, gps_period_s=args.gps_period_s,
                                compass_period_s=args.compass_period_s,
                                compose=args.compose))
