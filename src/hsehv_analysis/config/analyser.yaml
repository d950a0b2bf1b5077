analyser:
  ros__parameters:
    topic: "car/imu"           # acceleration topic
    type: "imu"                # imu (sensor_msgs/Imu) or accel (geometry_msgs/AccelStamped)
    sound_topic: ""            # std_msgs/Float64 dB(A); empty: none
    sample_rate: 0.0           # nominal rate [Hz]; 0: estimated from the first second of stamps
    boundary_mode: "velocity_plateau"
    plateau_fraction: 0.95     # [1]
    limit_preset: ""           # empty: no verdicts
    timeout: 2.0               # end a run after this long without data [s]
    live_window: 1.0           # window of the rolling live pk-pk value [s]
    live_rate: 2.0             # publish rate of the live value [Hz]
    axes: "x,y,z"
