"""Closed-form steady-state response of the model to the paper's sinusoidal rail excitation."""

from __future__ import annotations

import numpy as np

from .car import KLK2
from .sine import check_car_arrays, check_case, dynamic_stiffness_solve


def steady_peak_to_peak(
    k,
    c,
    l1,
    l2,
    *,
    m=KLK2.m,
    J=KLK2.J,
    load=0.0,
    speed=7.0,
    amplitude=1.0e-3,
    amplitude_right=0.0,
    wavelength=5.0,
    point=0.0,
) -> np.ndarray:
    """Closed-form steady-state peak-to-peak acceleration ``2 |P|`` [m/s^2] (frequency response).

    Elementwise complex arithmetic on the 2 x 2 dynamic stiffness, so millions of designs per second.
    """
    check_car_arrays(k, c, l1, l2, m=m, J=J, load=load)
    check_case(speed, wavelength)
    k, c, l1, l2 = (np.asarray(v, dtype=float) for v in (k, c, l1, l2))
    kappa = 2.0 * np.pi / wavelength
    omega = kappa * speed
    w2 = omega * omega
    lead = np.exp(1j * kappa * (l1 + l2))
    shoe = k + 1j * omega * c
    a00 = 4.0 * shoe - w2 * (np.asarray(m, dtype=float) + load)
    a01 = 2.0 * (l2 - l1) * shoe
    a11 = 2.0 * (l1 * l1 + l2 * l2) * shoe - w2 * np.asarray(J, dtype=float)
    amp = amplitude + amplitude_right
    x0, x1 = dynamic_stiffness_solve(a00, a01, a11, shoe * amp * (lead + 1.0), shoe * amp * (l2 - l1 * lead))
    return 2.0 * w2 * np.abs(x0 - point * x1)
