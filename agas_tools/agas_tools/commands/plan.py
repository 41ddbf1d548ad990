"""``agas plan``: plan a drop from a wind sounding and write the plan file ``agas fly`` flies."""

from __future__ import annotations

import argparse
from pathlib import Path

from agas_tools.commands.common import add_force_option, check_output
from agas_tools.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``plan`` subcommand."""
    parser = sub.add_parser(
        'plan', help='plan a drop (reference trajectory + CARP) from a wind sounding',
        description='Plan a drop the way the trajectory planner node does (the uncontrolled '
                    'canopy flown through the forecast wind, placed to end on the target at '
                    'the ENU origin) and write the plan file that `agas fly --plan` and the '
                    "planner node's plan_file take (format: agas_tools/HARDWARE.md). Exit "
                    'code 2 for a bad sounding or argument.')
    parser.add_argument('--sounding', type=Path, required=True, metavar='FILE',
                        help='forecast wind sounding (altitude m, speed m/s, direction-from '
                             'deg per line)')
    parser.add_argument('--release-altitude', type=float, required=True, metavar='M',
                        help='planned release height above the target ground, m')
    parser.add_argument('--canopy', default='c9', help='canopy parameter set: c9, g12 or a '
                        'canopy parameter file (YAML/JSON: D0, C_D0 or a measured descent '
                        'rate at a density, mass; agas_tools/HARDWARE.md) (default c9)')
    parser.add_argument('--descent', type=Path, default=None, metavar='FILE',
                        help='a descent in stages instead of --canopy: an optional drogue or '
                             'freefall stage down to the main activation height, then the '
                             'main canopy (YAML/JSON, agas_tools/HARDWARE.md)')
    parser.add_argument('--origin', type=float, nargs=3, metavar=('LAT', 'LON', 'HEIGHT'),
                        help='the target on the ground (ENU origin): WGS84 latitude and '
                             'longitude, deg, and ellipsoidal height, m (not MSL). Default: '
                             'the SITL origin on the Yuma Proving Ground')
    parser.add_argument('--ground-msl', type=float, default=None, metavar='M',
                        help='target ground elevation above mean sea level, for the air '
                             'density, m (default 150)')
    parser.add_argument('--plan-id', default='', help='identifier carried by the plan '
                        '(default: <sounding file name>@<release altitude>m)')
    parser.add_argument('--out', type=Path, required=True, metavar='PLAN.json',
                        help='plan file to write: JSON for .json, YAML otherwise')
    add_force_option(parser, '--out')
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``agas plan``."""
    from agas_common.node_support import ConfigError
    from agas_guidance.plan_messages import write_plan_file
    from agas_guidance.planner import RELEASE_ALTITUDE_RANGE_M
    from agas_guidance.planner_node import plan_record, PlannerNodeConfig
    import numpy as np

    def fail(text: str) -> int:
        raise UsageError(text)

    defaults = PlannerNodeConfig  # its class attributes are the fields' defaults
    low_m, high_m = RELEASE_ALTITUDE_RANGE_M
    if not low_m <= args.release_altitude <= high_m:
        return fail(f'--release-altitude must be in [{low_m:g}, {high_m:g}] m, got '
                    f'{args.release_altitude}')
    check_output(args.out, '--out', force=args.force)
    origin = args.origin or [defaults.origin_latitude_deg, defaults.origin_longitude_deg,
                             defaults.origin_ellipsoid_height_m]
    ground_msl_m = (args.ground_msl if args.ground_msl is not None
                    else defaults.ground_msl_m)
    try:
        cfg = PlannerNodeConfig(
            forecast_wind_file=str(args.sounding), plan_id=args.plan_id, canopy=args.canopy,
            descent_file=str(args.descent) if args.descent is not None else '',
            release_altitude_m=float(args.release_altitude), origin_latitude_deg=origin[0],
            origin_longitude_deg=origin[1], origin_ellipsoid_height_m=origin[2],
            ground_msl_m=float(ground_msl_m))
        record = plan_record(cfg)
    except ConfigError as error:
        return fail(str(error).replace('forecast_wind_file', '--sounding')
                    .replace('parameter canopy', '--canopy').replace('descent_file', '--descent')
                    .replace('ground_msl_m', '--ground-msl'))
    try:
        write_plan_file(args.out, record)
    except OSError as error:
        return fail(f'cannot write {args.out}: {error.strerror}')
    plan = record.plan
    carp_lat, carp_lon, _ = record.origin.enu_to_geodetic(
        [plan.carp_en_m[0, 0], plan.carp_en_m[0, 1], plan.release_altitude_m[0]])
    print(f'wrote {args.out}: plan {record.plan_id!r} ({record.canopy}), release '
          f'{plan.release_altitude_m[0]:.1f} m, {int(plan.n_points[0])} points, '
          f'{plan.t_s[0, -1]:.1f} s descent')
    if record.main_activation_altitude_m is not None:
        index = int(np.argmax(plan.altitude_m[0] <= record.main_activation_altitude_m))
        print(f'main canopy opens at {record.main_activation_altitude_m:.1f} m above the '
              f'target, {plan.t_s[0, index]:.1f} s after release, '
              f'{plan.t_s[0, -1] - plan.t_s[0, index]:.1f} s under the main')
    print(f'CARP ({plan.carp_en_m[0, 0]:.1f}, {plan.carp_en_m[0, 1]:.1f}) m ENU of the target '
          f'= lat {float(carp_lat):.6f}, lon {float(carp_lon):.6f} deg; target (ENU origin) '
          f'lat {record.origin.latitude_deg:.6f}, lon {record.origin.longitude_deg:.6f} deg, '
          f'{record.origin.ellipsoid_height_m:.1f} m ellipsoidal')
    return 0
