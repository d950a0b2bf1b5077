# GuideForce.msg: the actuator commands answering one GuideSensors sample
std_msgs/Header header    # stamp: copied from the GuideSensors it answers
uint64 sequence           # copied from the GuideSensors it answers
float64[4] force          # commanded force on the car at shoes 1-4, + towards +y [N]
