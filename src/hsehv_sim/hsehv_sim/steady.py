"""Closed-form steady-state response of the model to the paper's sinusoidal rail excitation."""

from __future__ import annotations

import numpy as np

from .batch import check_designs, check_case


def steady_peak_to_peak(k, c, l1, l2, *, m=1535.0, J=8090.0, load=0.0, speed=7.0, amplitude=1.0e-3,
                        amplitude_right=0.0, wavelength=5.0, point=0.0) -> np.ndarray:
    """Closed-form steady-state peak-to-peak acceleration ``2 |P|`` [m/s^2] (frequency response).

    Elementwise complex arithmetic on the 2 x 2 dynamic stiffness, so millions of designs per second.
    """
    check_designs(m, J, k, c, l1, l2, load)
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
    q0 = shoe * amp * (lead + 1.0)
    q1 = shoe * amp * (l2 - l1 * lead)
    det = a00 * a11 - a01 * a01
    x0 = (a11 * q0 - a01 * q1) / det
    x1 = (a00 * q1 - a01 * q0) / det
    return 2.0 * w2 * np.abs(x0 - point * x1)
