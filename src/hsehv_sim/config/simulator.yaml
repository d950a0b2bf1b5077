# Simulator node defaults: the KLK2 of the paper's Table 1 (empty car), SI units.
simulator:
  ros__parameters:
    m: 1535.0            # empty car mass [kg]
    J: 8090.0            # moment of inertia about the mass centre [kg m^2]
    k: 100000.0          # guide-shoe stiffness [N/m]
    c: 1000.0            # guide-shoe damping [N s/m]
    l1: 2.8              # mass centre to upper shoes [m]
    l2: 3.7              # mass centre to lower shoes [m]
    load: 0.0            # passenger load [kg]
    floor_point: 0.0     # height above the mass centre where the Imu acceleration is taken [m]
    frame_id: car_floor  # frame of the published Imu
    initial_state: equilibrium  # each trip starts in static equilibrium on the shoes (or: rest)
    # Active guide (issue 18, docs/control.md): actuators and sensors at the shoes, answered in
    # lockstep by a guide_controller on guide/sensors -> guide/force.
    active: false                # true: each sample waits for the guide controller's forces
    force_limit: 300.0           # largest force of one actuator [N]
    actuator_delay: 0.002        # transport delay of the actuators, a whole number of samples [s]
    actuator_bandwidth: 20.0     # corner of the actuators' first-order lag [Hz]
    sensor_ay_noise: 0.0029419949999999998  # accelerometer noise at the mass centre, 0.3 mg [m/s^2 rms]
    sensor_atheta_noise: 0.001   # angular-acceleration sensor noise [rad/s^2 rms]
    sensor_gap_noise: 1.0e-05    # gap sensor noise [m rms]
    sensor_seed: 0               # seed of the sensor noise, the same for every trip
    answer_timeout: 0.5          # longest wall-clock wait for one answer of the guide controller; MISSES_TO_PASSIVE (2) in a row: passive for the rest of the trip (2 x 0.5 s stays under the analyser's 2 s silence timeout) [s]
