# Defaults of the hsehv_opt optimiser: used by the `optimiser` node (--ros-args --params-file) and by
# `python -m hsehv_opt optimise --config`. SI units (k in N/m). Eq 23 bounds, Table 1 car, Sec 5.2 GA.
optimiser:
  ros__parameters:
    lower: [200000.0, 500.0, 6.4]       # k [N/m], c [N s/m], L [m]
    upper: [500000.0, 5000.0, 6.7]
    mass: 1535.0                        # empty car mass m [kg]
    inertia: 8090.0                     # moment of inertia J [kg m^2]
    rated_load: 1600.0                  # full load for the eq 21 constraints [kg]
    lower_shoe_distance: 3.7            # l2 [m]; l1 = L - l2
    speed: 7.0                          # [m/s]
    amplitude: 0.001                    # rail deviation A1 [m] (not given by the paper)
    wavelength: 5.0                     # [m]
    min_frequency: 2.0                  # eq 21 threshold at full load [Hz]
    objective: paper_pp                 # paper_pp, steady_pp, iso_max_pp, iso_a95
    coupled_frequencies: false
    use_d3: false                       # keep d3 instead of the eq 32 reduction
    duration: 10.0                      # paper_pp window [s]
    dt: 0.001                           # paper_pp step [s]
    start: rest                         # rest or steady
    trip_travel: 200.0                  # iso_* objectives: travel of the simulated jerk-limited trip [m]
    trip_dt: 0.002                      # iso_* objectives: time step of that trip [s]
    train_samples: 30                   # 10..2000
    test_samples: 10
    surrogate: auto                     # rsm, rsm_rbf, auto
    r2_threshold: 0.99
    max_refine: 3                       # refine iterations that add samples
    refine_samples: 10                  # samples added per refine iteration
    rbf_sigma: 0.0                      # Gaussian width on [0, 1]-scaled variables; 0: leave-one-out choice
    algorithm: nsga2                    # nsga2, spea2, smsemoa, moead
    engine: auto                        # auto (arrays for nsga2), pymoo, arrays (nsga2 only)
    population: 100
    generations: 500
    crossover: 0.8
    mutation: 0.2
    seed: 1
    weight: 0.6                         # lambda of eq 36
    verify_loads: [0.0, 400.0, 800.0, 1200.0, 1600.0]
    max_pareto: 100                     # node only: most Pareto designs in a response (evenly thinned along d1)
    pareto_dirs: []                     # node only, read-only: folders a request's pareto_csv may write in; empty: refused
    pareto_overwrite: false             # node only, read-only: a request's pareto_csv may replace an existing file
