# What the guidance controller decided and why, once per decision (paper Fig. 6-7).

uint8 MODE_WAITING = 0      # no plan, or no decision yet
uint8 MODE_DRIFTING = 1     # control off: inside the tolerance cone (or back within the deadband), or phase SAFE / ARMED
uint8 MODE_TRACKING = 2     # control on: steering back toward the plan
uint8 MODE_OUT_OF_GAS = 3   # control wanted but the gas budget is spent (budget enforced)
uint8 MODE_NO_FIX = 4       # no usable data: no new riser release (see faults); in lockstep
                            # simulation all risers are pressurized, on hardware the
                            # last good command is held for at most the stale timeout
uint8 MODE_LANDED = 5       # at or below ground level

# Fault bits (several may be active at once). A fault never causes a release.
uint32 FAULT_NONE = 0
uint32 FAULT_NO_FIX = 1           # NavSatFix status NO_FIX or UNKNOWN
uint32 FAULT_INVALID_FIX = 2      # NaN / infinite latitude, longitude or altitude
uint32 FAULT_FIX_JUMP = 4         # fix moved farther than the canopy could have moved
uint32 FAULT_STAMP_ORDER = 8      # fix or heading stamp out of order or in the future
uint32 FAULT_STALE_FIX = 16       # no fix for longer than the timeout
uint32 FAULT_NO_HEADING = 32      # heading missing, stale or NaN
uint32 FAULT_NO_PLAN = 64         # no plan received yet
uint32 FAULT_BAD_PLAN = 128       # plan malformed or for another target

# stamp: time of the decision (= stamp of the fix used); frame_id: "enu".
std_msgs/Header header

uint8 mode                     # one of MODE_*
uint32 faults                  # bitwise OR of FAULT_*
string fault_text              # human-readable list of the active faults ("" when none)

float64 altitude_m             # measured (GPS) height above the target ground, m
float64 planned_east_m         # planned ENU east position at that altitude, m
float64 planned_north_m        # planned ENU north position at that altitude, m
float64 error_east_m           # position error fix - plan, ENU east, m
float64 error_north_m          # position error fix - plan, ENU north, m
float64 error_m                # horizontal position error magnitude, m
float64 cone_radius_m          # tolerance-cone radius at this altitude, m
float64 heading_deg            # measured compass heading used, deg clockwise from north

bool control_on                # hysteresis state: true between leaving the cone and re-entering the deadband
uint32 inputs_used             # cumulative inputs (riser releases), count
int32 inputs_remaining         # inputs left in the budget, count; -1 if not enforced

# The guidance law flown (agas_guidance.laws, by name; docs/WRITING_A_LAW.md).
string law                     # law name, e.g. "paper", "none", "wind_ipp" or a plug-in's
string law_params              # the law's parameters as set, "KEY=VALUE,KEY=VALUE" ("" = defaults)
string law_version             # "package==version" of the package providing the law
string[] diagnostic_names      # the law's own diagnostics of this decision, names carry units
                               # (e.g. "wind_east_m_s"); empty for the paper's law
float64[] diagnostic_values    # their values, same order; NaN where not available
# Flight phase (agas_guidance.flight_phase): the law steers only while GUIDING.
uint8 PHASE_SAFE = 0          # on the ground or in the aircraft: every riser pressurized, no input
uint8 PHASE_ARMED = 1         # released (falling), waiting for the canopy: nothing commanded
uint8 PHASE_GUIDING = 2       # the canopy flies: the law decides at the control rate
uint8 PHASE_LANDED = 3        # touchdown: every riser pressurized, no input after it, for good
uint32 FAULT_FAR_FROM_PLAN = 256  # fix farther than max_plan_distance_m from the plan: steers nothing
uint8 phase                   # one of PHASE_*
uint32 FAULT_HEIGHT_RANGE = 512     # GUIDING: height above the target outside the plan's range plus a margin
uint32 FAULT_OLD_FIX = 1024         # fix stamped longer ago than max_fix_age_s (receive clock)
uint32 FAULT_POOR_ACCURACY = 2048   # horizontal sd from position_covariance over max_horizontal_sd_m
uint32 FAULT_FROZEN_ALTITUDE = 4096 # GUIDING: altitude frozen (a 2-D fix) while the canopy descends
uint32 FAULT_BAD_HEADING = 8192     # heading outside [0, 360) degrees: refused, not wrapped
uint32 FAULT_TOO_FAST = 16384       # GUIDING: fixes move faster than the canopy plus the wind's error
