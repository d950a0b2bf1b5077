# guide_controller node defaults: the nominal KLK2 of the paper's Table 1 (empty car), the LQG, SI units.
# The car is the one the controller is designed for (nominal or identified), not the simulated plant.
guide_controller:
  ros__parameters:
    controller: lqr          # none, skyhook, lqr (LQG), map (rail-map feedforward) or lqr_map
    force_limit: 300.0       # largest command per actuator [N]
    dt: 0.001                # sample period designed for; redesigned for the dt the sensors carry [s]
    m: 1535.0                # empty car mass [kg]
    J: 8090.0                # moment of inertia about the mass centre [kg m^2]
    k: 100000.0              # guide-shoe stiffness [N/m]
    c: 1000.0                # guide-shoe damping [N s/m]
    l1: 2.8                  # mass centre to upper shoes [m]
    l2: 3.7                  # mass centre to lower shoes [m]
    load: 0.0                # passenger load [kg]
    rail_map: ''             # rail map file (CSV or JSON, hsehv_control.railmap) for map and lqr_map
    map_dirs: []             # directories a rail_map may lie in; empty: any readable regular file
    # The controller's own options (hsehv_control.controllers); each controller takes the ones it
    # knows. A value equal to the library default is left to the controller (-1: automatic).
    options.gain: -1.0           # skyhook damping per shoe; -1: 0.7 sqrt(k m) [N s/m]
    options.highpass_hz: 0.1     # skyhook: corner of the leaky velocity integration [Hz]
    options.accel_weight: 1.0    # lqr: weight on (y'' / 1 mg)^2 [1]
    options.rot_weight: 0.3      # lqr: weight on (1 m theta'' / 1 mg)^2 [1]
    options.gap_weight: 0.02     # lqr: weight on (gap / 1 mm)^2 per shoe [1]
    options.force_weight: 0.002  # lqr: weight on (command / 100 N)^2 per shoe [1]
    options.speed: 7.0           # lqr: car speed of the rail model [m/s]
    options.rail_noise: 1.0      # lqr: scale of the rail model's FRA class 6 rate intensity [1]
    options.model_noise: 0.05    # lqr: process noise on the car's accelerations [m/s^2 rms per sqrt(s)]
    options.leak_hz: 0.05        # lqr: leak of the rail states [Hz]
    options.disturbance_noise: 0.5   # lqr: drive of the unknown-force states (model error) [m/s^3 rms per sqrt(s)]
    options.delay_s: 0.002       # lqr, map, lqr_map: actuator transport delay assumed [s]
    options.bandwidth_hz: 20.0   # lqr, map, lqr_map: actuator bandwidth assumed [Hz]
    options.ay_noise: 0.0029419949999999998  # lqr: accelerometer noise assumed, 0.3 mg [m/s^2 rms]
    options.atheta_noise: 0.001  # lqr: angular-acceleration noise assumed [rad/s^2 rms]
    options.gap_noise: 1.0e-05   # lqr: gap-sensor noise assumed [m rms]
    options.preview_s: -1.0      # map, lqr_map: look-ahead; -1: actuator delay + lag time constant [s]
    options.map_gain: 1.0        # map, lqr_map: fraction of the mapped rail force cancelled [1]
