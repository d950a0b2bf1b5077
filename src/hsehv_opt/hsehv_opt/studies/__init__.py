"""Studies around the paper's method (ROS-free), one module each.

- :mod:`.table2`: the paper's Table 2 as data and its report (``python -m hsehv_opt table2``).
- :mod:`.direct`: direct optimisation of the true model and how far the surrogate's optimum lies from
  it (``python -m hsehv_opt direct``).
- :mod:`.comparison`: Table-5-style comparison of the GAs over seeds (``python -m hsehv_opt compare``).
- :mod:`.sweep`: design sweeps of the true model on Dask, a grid or a Latin hypercube of (k, c, L)
  at every load (``python -m hsehv_opt sweep``).
"""
