"""Numbers printed in the paper (Qiu et al. 2020), kept for comparison only: the one home of them.

Table 2 uses the paper's units: x1 = k in kN/m, x2 = c in N s/m, x3 = L in m, d1 in m/s^2,
d2 and d3 in Hz (minus the natural frequencies). Row 7's d3 (-5.92) is a misprint of -5.82.
The Table 1 car itself is :data:`hsehv_sim.car.KLK2`.
"""

from __future__ import annotations

from .car import KLK2, KLK2_RATED_LOAD

TABLE1 = {
    'J': KLK2.J,
    'm': KLK2.m,
    'rated_load': KLK2_RATED_LOAD,
    'k': KLK2.k,
    'c': KLK2.c,
    'l1': KLK2.l1,
    'l2': KLK2.l2,
}
"""Table 1 as a mapping (from :data:`hsehv_sim.car.KLK2`) [kg, kg m^2, N/m, N s/m, m]."""
TABLE1_FREQUENCIES_HZ = (2.57, 3.67)

TABLE2 = (
    (360.9, 1494, 6.432, 0.503, -4.88, -6.91),
    (346.6, 4952, 6.570, 0.268, -4.78, -6.90),
    (487.4, 3031, 6.457, 0.404, -5.67, -8.06),
    (321.2, 3527, 6.503, 0.318, -4.60, -6.58),
    (454.3, 3710, 6.649, 0.311, -5.48, -7.98),
    (279.4, 1853, 6.478, 0.383, -4.29, -6.12),
    (239.2, 637, 6.687, 0.357, -3.97, -5.92),
    (226.4, 4346, 6.596, 0.219, -3.87, -5.59),
    (434.3, 1107, 6.673, 0.452, -5.35, -7.83),
    (335.9, 2489, 6.485, 0.391, -4.71, -6.72),
    (255.1, 4205, 6.665, 0.223, -4.10, -5.99),
    (445.6, 4421, 6.624, 0.294, -5.42, -7.88),
    (370.7, 3448, 6.619, 0.327, -4.95, -7.18),
    (406.2, 2255, 6.653, 0.388, -5.18, -7.55),
    (391.7, 2081, 6.563, 0.435, -5.08, -7.32),
    (423.0, 3297, 6.521, 0.384, -5.28, -7.57),
    (265.3, 3845, 6.441, 0.295, -4.18, -5.93),
    (244.6, 765, 6.559, 0.403, -4.02, -5.79),
    (307.7, 1285, 6.517, 0.410, -4.51, -6.46),
    (290.0, 3071, 6.542, 0.306, -4.38, -6.29),
    (494.4, 4799, 6.411, 0.335, -5.71, -8.07),
    (386.0, 2715, 6.460, 0.429, -5.05, -7.18),
    (413.5, 4601, 6.588, 0.300, -5.22, -7.55),
    (353.7, 1076, 6.499, 0.505, -4.83, -6.90),
    (286.3, 3994, 6.635, 0.246, -4.35, -6.32),
    (477.3, 862, 6.425, 0.584, -5.61, -7.94),
    (314.2, 2392, 6.605, 0.334, -4.55, -6.60),
    (203.1, 1662, 6.533, 0.296, -3.66, -5.26),
    (465.0, 1849, 6.693, 0.377, -5.54, -8.12),
    (217.9, 2765, 6.405, 0.299, -3.79, -5.35),
)
TABLE2_MISPRINTED_D3_ROW = 7

PP_AT_7_M_S = 0.350
"""Peak-to-peak horizontal acceleration of the initial design at 7 m/s (Fig 4d) [m/s^2]."""
PP_J_4000_12000 = (0.343, 0.379)
"""Peak-to-peak at J = 4000 and 12000 kg m^2 (Sec 3.2.1) [m/s^2]."""
OPTIMUM = {
    'k': 228.84e3,
    'c': 4754.9,
    'L': 6.7,
    'd1_surrogate': 0.184,
    'd1_verified': 0.179,
    'f1': 3.77,
    'f2': 5.70,
}
"""The paper's chosen design (eq 37, Sec 6.1) in SI units, and its figures."""
TABLE4 = {
    'load': (0, 400, 800, 1200, 1600),
    'pp': (0.178, 0.174, 0.185, 0.177, 0.183),
    'f1': (3.77, 3.46, 3.15, 2.91, 2.72),
    'f2': (5.70, 5.70, 5.70, 5.70, 5.70),
}
"""Load sweep of the optimised design (Table 4)."""
TABLE4_LOADS = tuple(float(v) for v in TABLE4['load'])
"""Table 4 loads [kg]."""
PROTOTYPE_ISO = {'max_pkpk': 0.194, 'a95': 0.122}
"""ISO 18738 figures measured on the prototype with the optimised design [m/s^2]."""

EQ31_PRINTED = (
    -2.4532e-6,
    6.1802e-9,
    0.1149,
    -6.7550e-8,
    -5.7386e-4,
    4.3632e-5,
    6.1695e-3,
    -6.1694e-4,
    -1.7542,
    6.5734,
)
"""Eq 31 as printed, in its term order (x1^2, x2^2, x3^2, x1x2, x1x3, x2x3, x1, x2, x3, 1), x1 in kN/m."""
EQ31_MISPRINTED_INDEX = 7
"""The x2 coefficient of eq 31 is a misprint: a least-squares fit of Table 2 gives about -3.4745e-4."""
EQ32_P1, EQ32_P2 = 1.431, -0.0423
"""Eq 32: d3 = p1 d2 + p2."""
EQ37_DESIGN_PAPER_UNITS = (228.84, 4754.9, 6.7)
"""Eq 37: the paper's chosen design (k [kN/m], c [N s/m], L [m]); :data:`OPTIMUM` in SI."""
EQ37_OBJECTIVES = (0.184, -3.89)
"""Eq 37: the surrogate objectives (d1 [m/s^2], d2 [Hz]) of the chosen design."""
