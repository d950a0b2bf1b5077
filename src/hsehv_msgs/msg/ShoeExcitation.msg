# Guide-rail deviation seen by the four guide shoes at one instant of a trip.
# Shoe order (the paper's numbering): 1 upper-left, 2 lower-left, 3 upper-right, 4 lower-right.
# "Left" rail = rail 1 (amplitude A1 in the paper), "right" rail = rail 2 (A2).
std_msgs/Header header        # stamp: simulated time of this sample
uint32 trip                   # trip number, 1 for the first trip of the node
uint64 sequence               # sample index within the trip, 0 at the trip start
float64 dt                    # nominal sample period [s]
float64 trip_time             # simulated time since the start of the trip [s]
float64 car_height            # height of the car mass centre above the lowest landing [m]
float64 car_speed             # vertical speed of the car, + up [m/s]
float64 car_acceleration      # vertical acceleration of the car, + up [m/s^2]
float64[4] displacement       # horizontal rail deviation at shoes 1-4, + towards +y [m]
float64[4] velocity           # time derivative of displacement at shoes 1-4 [m/s]
bool trip_end                 # true on the last sample of the trip
