# A block of consecutive states of the 2-DOF car model (y, theta), one per excitation sample.
# Sample i of the block is sample first_sequence + i of the trip.
std_msgs/Header header        # stamp: simulated time of the first sample of the block
uint32 trip                   # trip number the states belong to
uint64 trip_id                # unique trip id, copied from the excitation [ns since the Unix epoch]
uint64 trip_samples           # number of samples the whole trip holds [1]
uint64 first_sequence         # index within the trip of the first sample
float64 dt                    # sample period [s]
float64 floor_point_offset    # height of the evaluated floor point above the mass centre (negative: below) [m]
float64[] trip_time           # simulated time since the start of the trip, per sample [s]
float64[] y                   # horizontal displacement of the mass centre, + right [m]
float64[] theta               # rotation about the mass centre, + counter-clockwise [rad]
float64[] y_dot               # horizontal velocity of the mass centre [m/s]
float64[] theta_dot           # angular velocity [rad/s]
float64[] y_ddot              # horizontal acceleration of the mass centre [m/s^2]
float64[] theta_ddot          # angular acceleration [rad/s^2]
float64[] floor_acceleration  # horizontal acceleration at the floor point [m/s^2]
float64[] car_speed           # vertical speed of the car, + up [m/s]
float64[] car_acceleration    # vertical acceleration of the car, + up, gravity excluded [m/s^2]
bool trip_end                 # true when the block ends the trip
bool active                   # true when the active guide ran in this block (simulator active: true)
float64[] force               # force acting on the car at shoes 1-4 over each sample (held over the step), 4 values per sample, sample-major; empty when not active [N]
uint64 force_missing          # samples of this block that got no valid answer from the guide controller (missing, late or non-finite: zero force commanded) [1]
