# Defaults of the analyser node (the one home of its defaults; every parameter is read at start-up).
analyser:
  ros__parameters:
    topic: "car/imu"            # acceleration topic
    type: "imu"                 # imu (sensor_msgs/Imu), accel (geometry_msgs/AccelStamped) or car_state (hsehv_msgs/CarState blocks)
    reliability: "reliable"     # reliable or best_effort (for best-effort sensor drivers)
    depth: 100000               # keep-last depth of the acceleration subscription: what DDS holds while intake is busy [messages]
    intake_limit: 2000000       # messages held between intake and analysis before new ones are dropped (and counted) [messages]
    sound_topic: ""             # std_msgs/Float64 dB(A); empty: none
    sample_rate: 0.0            # nominal rate [Hz]; 0: the median stamp step of the first 64 samples (CarState: dt)
    boundary_mode: "velocity_plateau"   # velocity_plateau, jerk or distance
    plateau_fraction: 0.95      # plateau level as a fraction of v_max [1]
    limit_preset: ""            # limit preset name for verdicts (see config/limits.yaml); empty: no verdicts
    timeout: 2.0                # silence that ends a run and starts detection afresh [s]
    still_time: 1.0             # stillness that ends a run; the library's SegmenterOptions.still_s, as in file analysis [s]
    rest_std: 0.05              # largest z standard deviation (and trend) of a still window [m/s^2]
    settle_time: 0.5            # stillness needed right before a run for it to be complete [s]
    confirm_rest_time: 120.0    # stillness that proves rest after a mid-trip start; longer than any constant-speed phase [s]
    jump_time: 1.0              # a step between stamps longer than this is a time jump: the run is cut [s]
    max_speed: 25.0             # a run faster than this had a wrong rest level and is cut [m/s]
    live_window: 1.0            # window of the rolling live pk-pk value [s]
    live_rate: 2.0              # publish rate of the live value [Hz]
    axes: "x,y,z"               # source axes for X, Y, Z with signs, e.g. "-y,x,z"
    bag_timeout: 600.0          # time budget of one ~/analyse_bag request [s]
    bag_dirs: []                # directories ~/analyse_bag may read from; empty: any
    guide_state_topic: ""       # CarState topic of an active-guide simulator: unanswered guide forces become a warning of the run; empty: none
    diagnose: false             # also publish hsehv_msgs/RideDiagnostics per run on ride_diagnostics (docs/diagnosis.md)
