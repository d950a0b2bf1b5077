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
