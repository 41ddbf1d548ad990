# The reference trajectory the guidance tracks, planned from a wind forecast, and the
# computed air release point (CARP). Published transient-local so a late-joining
# guidance node still receives it.
#
# Frame: local ENU tangent plane (REP-103: x east, y north, z up) whose origin is the
# geodetic point origin_* below (normally the target on the ground). All arrays have
# one entry per trajectory point, ordered from release (highest) to touchdown (lowest).

# stamp: when the plan was made; frame_id: "enu".
std_msgs/Header header

string plan_id                 # free-form identifier of the plan (e.g. forecast file and seed)
string canopy                  # canopy parameter set the plan was flown with ("c9", "g12")

# ENU origin (WGS84). Altitudes (*altitude_m) in this message are heights above the
# origin; the origin's own height is its ellipsoidal height.
float64 origin_latitude_deg        # geodetic latitude of the ENU origin, degrees, +north
float64 origin_longitude_deg       # geodetic longitude of the ENU origin, degrees, +east
float64 origin_ellipsoid_height_m  # WGS84 ellipsoidal height of the ENU origin, m

float64 target_east_m          # target position, ENU east, m
float64 target_north_m         # target position, ENU north, m
float64 carp_east_m            # computed air release point, ENU east, m
float64 carp_north_m           # computed air release point, ENU north, m
float64 release_altitude_m     # planned release height above the origin, m

float64[] t_s                  # time since release at each point, s
float64[] altitude_m           # height above the origin (ENU up) at each point, m; strictly decreasing
float64[] east_m               # planned ENU east position at each point, m
float64[] north_m              # planned ENU north position at each point, m
