# Defaults of the trajectory_planner node (TrajectoryPlannerNode, agas_guidance.planner_node).
# Set exactly one of forecast_wind_file and plan_file. Read once at start-up (read-only).
/**:
  ros__parameters:
    forecast_wind_file: ''       # sounding of the forecast wind to plan with
    plan_file: ''                # or: publish this plan file (JSON / YAML) as it is
    output_plan_file: ''         # write the published plan here (.json or .yaml); '' = no
    plan_id: ''                  # '' = derived from the input file name
    canopy: c9                   # canopy parameter set: c9, g12 or a canopy file (YAML/JSON)
    descent_file: ''             # or: a descent in stages (drogue/freefall, then main)
    release_altitude_m: 1200.0   # planned release height above the target ground, m
    target_east_m: 0.0           # target, ENU east of the origin, m
    target_north_m: 0.0          # target, ENU north of the origin, m
    origin_latitude_deg: 33.0    # ENU origin, WGS84 latitude, deg
    origin_longitude_deg: -114.3 # ENU origin longitude, deg east
    origin_ellipsoid_height_m: 150.0  # ENU origin, WGS84 ellipsoidal height, m (not MSL)
    dt_s: 0.05                   # integration step of the planner's plant model, s
    ground_msl_m: 150.0          # target ground above mean sea level, m
    altitude_step_m: 1.0         # altitude spacing of the plan points, m
    # Model parameters, one per field of the core's dataclass (`agas config show` gives
    # each one's unit and source; `agas sitl --config FILE` sets them from a study config).
    canopy_model:  # values of the canopy set (here c9's); overrides plan another canopy
      nominal_diameter_m: 8.5344
      drag_coefficient: 0.73
      suspended_mass_kg: 137.0
      profile_diameter_ratio: 0.67
      apparent_mass_factor: 1.0
