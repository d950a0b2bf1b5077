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
