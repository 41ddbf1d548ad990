"""TrajectoryPlannerNode: plans the reference trajectory and the CARP, publishes it once.

A thin wrapper around :func:`agas_guidance.planner.make_plan`: the uncontrolled canopy
flown through the forecast wind (``forecast_wind_file``) from ``release_altitude_m``,
placed to end on the target. The plan is published once on ``guidance/plan`` with the
transient-local QoS of ``agas_common.conventions.QOS_PLAN``, so a guidance node that
starts (or restarts) later still receives it; the node stays up to serve late joiners.

Alternatively ``plan_file`` publishes a plan read from a JSON / YAML file (the keys of
:func:`agas_guidance.planner.plan_to_dict` plus the origin, canopy and plan id; e.g. one
made by ``agas plan`` and uploaded to the hardware, see ``agas_tools/HARDWARE.md``). The
file's origin is used; the origin parameters only stand in for a file that has none (with
a warning). ``output_plan_file`` writes the plan published to a file of that form.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import time
from typing import Callable

from agas_common.conventions import QOS_PLAN, TOPIC_PLAN
from agas_common.dataclass_params import declare_dataclass
from agas_common.node_support import ConfigError, declare, run_node
from agas_guidance.descent import Descent, load_descent_file
from agas_guidance.plan_messages import PlanRecord, read_plan_file, write_plan_file
from agas_guidance.planner import make_staged_plans, RELEASE_ALTITUDE_RANGE_M
from agas_msgs.msg import PlannedTrajectory
from agas_sensors.geodesy import GeoOrigin
from agas_sensors.origin_parameters import declare_origin, origin_from_parameters
from agas_sim_plant.atmosphere import GROUND_MSL_MAX_M, GROUND_MSL_MIN_M
from agas_sim_plant.canopy import CanopyParams, load_canopy
from agas_sim_plant.wind import load_sounding, SoundingError
from rclpy.node import Node

NODE_NAME = 'trajectory_planner'


@dataclass(frozen=True)
class PlannerNodeConfig:
    """Parameters of :class:`TrajectoryPlannerNode` (see ``config/trajectory_planner.yaml``)."""

    forecast_wind_file: str = ''
    plan_file: str = ''
    output_plan_file: str = ''
    plan_id: str = ''
    canopy: str = 'c9'
    descent_file: str = ''
    release_altitude_m: float = 1200.0
    target_east_m: float = 0.0
    target_north_m: float = 0.0
    origin_latitude_deg: float = GeoOrigin.latitude_deg
    origin_longitude_deg: float = GeoOrigin.longitude_deg
    origin_ellipsoid_height_m: float = GeoOrigin.ellipsoid_height_m
    dt_s: float = 0.05
    ground_msl_m: float = 150.0
    altitude_step_m: float = 1.0

    def __post_init__(self) -> None:
        """Check the choice of source, the canopy and the origin.

        Raises:
            ConfigError: naming the parameter.
        """
        if bool(self.forecast_wind_file) == bool(self.plan_file):
            raise ConfigError('set exactly one of forecast_wind_file (plan from a forecast) '
                              'and plan_file (publish a plan from a file)')
        try:
            load_canopy(self.canopy)
        except ValueError as error:
            raise ConfigError(f'parameter canopy: {error}') from None
        _ = self.origin  # validates the origin
        low_m, high_m = RELEASE_ALTITUDE_RANGE_M
        if not low_m <= self.release_altitude_m <= high_m:
            raise ConfigError(f'release_altitude_m must be in [{low_m:g}, {high_m:g}] m, got '
                              f'{self.release_altitude_m!r}')
        if not GROUND_MSL_MIN_M <= self.ground_msl_m <= GROUND_MSL_MAX_M:
            raise ConfigError(f'ground_msl_m must be in [{GROUND_MSL_MIN_M:g}, '
                              f'{GROUND_MSL_MAX_M:g}] m, got {self.ground_msl_m!r}')

    @property
    def origin(self) -> GeoOrigin:
        """Return the ENU origin of the plan; raises ConfigError when out of range."""
        return origin_from_parameters(self.origin_latitude_deg, self.origin_longitude_deg,
                                      self.origin_ellipsoid_height_m)


def declare_config(node: Node) -> PlannerNodeConfig:
    """Declare every parameter on ``node`` and read them into a :class:`PlannerNodeConfig`."""
    d = PlannerNodeConfig
    return PlannerNodeConfig(
        forecast_wind_file=declare(node, 'forecast_wind_file', d.forecast_wind_file,
                                   'sounding file of the forecast wind to plan with '
                                   "('' when plan_file is set)"),
        plan_file=declare(node, 'plan_file', d.plan_file, 'publish this plan file (JSON or '
                          "YAML) instead of planning ('' = plan from forecast_wind_file)"),
        output_plan_file=declare(node, 'output_plan_file', d.output_plan_file,
                                 'write the published plan to this file, .json or .yaml '
                                 "('' = do not write)"),
        plan_id=declare(node, 'plan_id', d.plan_id, "identifier carried by the plan ('' = "
                        'derived from the input file name)'),
        canopy=declare(node, 'canopy', d.canopy, "canopy parameter set: 'c9', 'g12' or a "
                       'canopy parameter file (YAML / JSON, agas_tools/HARDWARE.md)'),
        descent_file=declare(node, 'descent_file', d.descent_file, 'descent in stages (drogue '
                             "or freefall, then the main; YAML / JSON) instead of canopy ('' "
                             '= canopy from release)'),
        release_altitude_m=declare(node, 'release_altitude_m', d.release_altitude_m,
                                   'planned release height above the target ground, m',
                                   min_value=1.0, max_value=20000.0),
        target_east_m=declare(node, 'target_east_m', d.target_east_m,
                              'target, ENU east of the origin, m', min_value=-1e6,
                              max_value=1e6),
        target_north_m=declare(node, 'target_north_m', d.target_north_m,
                               'target, ENU north of the origin, m', min_value=-1e6,
                               max_value=1e6),
        **declare_origin(node, d.origin_latitude_deg, d.origin_longitude_deg,
                         d.origin_ellipsoid_height_m),
        dt_s=declare(node, 'dt_s', d.dt_s, "integration step of the planner's plant model, s",
                     min_value=1e-4, max_value=1.0),
        ground_msl_m=declare(node, 'ground_msl_m', d.ground_msl_m,
                             'target ground elevation above mean sea level (air density), m',
                             min_value=-500.0, max_value=9000.0),
        altitude_step_m=declare(node, 'altitude_step_m', d.altitude_step_m,
                                'altitude spacing of the published plan points, m',
                                min_value=0.01, max_value=100.0),
    )


def plan_record(cfg: PlannerNodeConfig, warn: Callable[[str], None] | None = None,
                canopy: CanopyParams | None = None) -> PlanRecord:
    """Make (or read) the plan the node publishes.

    Args:
        cfg: the node's parameters.
        warn: called with one line when a plan file lacks its origin (the origin
            parameters are then used).
        canopy: the canopy planned with (default: the set ``cfg.canopy`` as is).

    Raises:
        ConfigError: for an unreadable or malformed sounding or plan file, or a failed plan.
    """
    if cfg.plan_file:
        default_origin = cfg.origin
        try:
            record = read_plan_file(cfg.plan_file, default_origin=default_origin)
        except OSError as error:
            raise ConfigError(f'plan_file: cannot read {cfg.plan_file!r}: '
                              f'{error.strerror}') from None
        except ValueError as error:
            raise ConfigError(f'plan_file: {error}') from None
        # The default is taken (as is) only when the file holds none of the origin fields.
        if record.origin is default_origin and warn is not None:
            warn(f'plan_file {cfg.plan_file} holds no origin: using the origin '
                 f'parameters ({default_origin.latitude_deg}, {default_origin.longitude_deg}, '
                 f'{default_origin.ellipsoid_height_m} m)')
        return PlanRecord(record.plan, record.origin, record.canopy or cfg.canopy,
                          cfg.plan_id or record.plan_id or Path(cfg.plan_file).name)
    try:
        forecast = load_sounding(cfg.forecast_wind_file)
    except SoundingError as error:
        raise ConfigError(f'forecast_wind_file: {error}') from None
    except OSError as error:
        raise ConfigError(f'forecast_wind_file: cannot read {cfg.forecast_wind_file!r}: '
                          f'{error.strerror}') from None
    if cfg.descent_file:
        try:
            descent = load_descent_file(cfg.descent_file)
        except ValueError as error:
            raise ConfigError(f'descent_file: {error}') from None
    else:
        descent = Descent.single(canopy or load_canopy(cfg.canopy))
    try:
        plan = make_staged_plans(descent, forecast, [cfg.release_altitude_m],
                                 target_en_m=(cfg.target_east_m, cfg.target_north_m),
                                 dt_s=cfg.dt_s, ground_msl_m=cfg.ground_msl_m,
                                 altitude_step_m=cfg.altitude_step_m)
    except (ValueError, RuntimeError) as error:
        raise ConfigError(f'planning failed: {error}') from None
    plan_id = cfg.plan_id or f'{Path(cfg.forecast_wind_file).name}@{cfg.release_altitude_m:g}m'
    return PlanRecord(plan, cfg.origin, descent.name, plan_id,
                      descent.main_activation_altitude_m)


class TrajectoryPlannerNode(Node):
    """Publishes one plan, transient local (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        self.config = declare_config(self)
        start_s = time.monotonic()
        # The canopy set's values, each overridable (canopy_model.*: a study config's canopy).
        self.canopy = declare_dataclass(self, 'canopy_model', load_canopy(self.config.canopy),
                                        exclude=('name',))
        self.record = plan_record(self.config, self.get_logger().warning, self.canopy)
        elapsed_s = time.monotonic() - start_s
        if self.config.output_plan_file:
            try:
                write_plan_file(self.config.output_plan_file, self.record)
            except OSError as error:
                raise ConfigError(f'output_plan_file: cannot write '
                                  f'{self.config.output_plan_file!r}: {error.strerror}') from None
        self._pub = self.create_publisher(PlannedTrajectory, TOPIC_PLAN, QOS_PLAN)
        self._pub.publish(self.record.to_msg(self.get_clock().now().to_msg()))
        plan = self.record.plan
        self.get_logger().info(
            f'plan {self.record.plan_id!r}: CARP ({plan.carp_en_m[0, 0]:.1f}, '
            f'{plan.carp_en_m[0, 1]:.1f}) m ENU, release {plan.release_altitude_m[0]:.1f} m, '
            f'{int(plan.n_points[0])} points, {plan.t_s[0, -1]:.1f} s descent '
            f'(made in {elapsed_s:.2f} s)')


def main(args: list[str] | None = None) -> int:
    """Console script ``trajectory_planner``."""
    return run_node(TrajectoryPlannerNode, NODE_NAME, args)


if __name__ == '__main__':
    raise SystemExit(main())
