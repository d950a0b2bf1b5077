# GuideSensors.msg: what the active guide's sensors read at one sample
std_msgs/Header header    # stamp: simulated time of the sample
uint64 sequence           # sample index since the start of the run
float64 dt                # sample period [s]
float64 car_height        # height of the car mass centre above the lowest landing [m]
float64 car_speed         # vertical speed of the car, + up [m/s]
float64 ay                # measured side-to-side acceleration at the mass centre [m/s^2]
float64 atheta            # measured angular acceleration about the mass centre [rad/s^2]
float64[4] gap            # measured deflection at shoes 1-4: rail deviation minus shoe displacement [m]
