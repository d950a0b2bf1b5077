# The end-to-end study (make demo): the paper's KLK2 at 7 m/s, SI units.
trip:
  sample_rate: 1000.0       # excitation and Imu samples per simulated second [Hz]
  time_scale: 2.0           # simulated seconds per wall second
  travel: 100.0             # trip height [m]
  speed: 7.0                # rated speed [m/s]
  acceleration: 1.0         # [m/s^2]
  jerk: 1.5                 # [m/s^3]
  dwell: 2.0                # rest before and after the trip [s]
  amplitude_left: 0.001     # rail amplitude A1 [m] (the paper does not give it)
  wavelength: 5.0           # [m]
optimise:                   # the Optimise request: the paper's settings (Sec 5.2)
  population: 100
  generations: 500
  crossover: 0.8
  mutation: 0.2
  train_samples: 30
  test_samples: 10
  algorithm: nsga2
  objective: iso_max_pp     # d1 = ISO 18738 max pk-pk of Wd-weighted y at constant speed over a whole
                            # trip. The paper's unweighted d1 from rest (paper_pp) is dominated by the
                            # start transient and rises with k, so no design inside the bounds beats
                            # the initial one on it (see docs/reproduction.md); it is still reported.
  weight: 0.6
  seed: 1
loads: [0.0, 400.0, 800.0, 1200.0, 1600.0]   # Table 4 load sweep [kg]
ride:                       # the realistic case (ride_case.py, docs/identification.md): ride, diagnose, identify, optimise
  enabled: true
  car: {m: 1535.0, J: 8090.0, k: 100000.0, c: 1000.0, l1: 2.8, l2: 3.7}   # the measured car (Table 1)
  travel: 300.0             # up then down [m]
  speed: 7.0                # [m/s]
  acceleration: 1.0         # [m/s^2]
  jerk: 1.5                 # [m/s^3]
  dwell: 2.0                # rest before and after each trip [s]
  gap: 3.0                  # rest between the up and the down trip in the recording [s]
  roughness_scale: 0.1      # x the FRA class 6 alignment PSD (Hamid et al. 1983): 0.20 mm rms in 2-10 m
  joint_rms: 0.0001         # rms step at the rail joints [m]
  joint_spacing: 5.0        # rail length between joints [m] (two bracket spacings of 2.5 m)
  offset_sections: [100.0]  # lower joints of rail sections set off line [m]
  section_offset: 0.001     # how far [m]: a 1 mm step at both joints of that section
  sample_rate: 256.0        # instrument rate [Hz] (EVA-625)
  noise_mg: 0.5             # sensor noise per axis [mg rms]
  seed: 3                   # rail and noise seed
  diagnose_modes: false     # the diagnosis' output-only modal fit (slow); the modes come from ~/identify
active:                     # the third case (active_case.py, docs/control.md): the ride case car with active guides, in lockstep through the ROS graph
  enabled: true
  start_height: 80.0        # mass-centre height where the section starts [m] (the section off line begins at 100 m)
  length: 28.0              # constant-speed section ridden [m]
  speed: 7.0                # [m/s]
  controllers: [none, skyhook, lqr, lqr_map]   # none first: its recorded sensors give lqr_map its rail map
