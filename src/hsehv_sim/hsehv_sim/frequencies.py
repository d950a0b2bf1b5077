"""Natural frequencies of the 2-DOF model: the paper's decoupled eq 17 and the coupled modes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .car import CarParameters, geometry_matrix
from .statespace import state_matrix


def decoupled_frequencies(k, l1, l2, *, m, J, load=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Paper eq 17 (ignores the coupling term K12): ``f1 = sqrt(4k/(m+load))/2pi``,
    ``f2 = sqrt(2k(l1^2+l2^2)/J)/2pi`` [Hz]. Broadcasts over arrays."""
    k = np.asarray(k, dtype=float)
    f1 = np.sqrt(4.0 * k / (np.asarray(m, dtype=float) + load)) / (2.0 * np.pi)
    f2 = np.sqrt(2.0 * k * (np.asarray(l1) ** 2 + np.asarray(l2) ** 2) / J) / (2.0 * np.pi)
    return f1, f2


def coupled_frequencies(k, l1, l2, *, m, J, load=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Undamped eigenfrequencies of ``K - w^2 M`` with the coupling kept, ascending [Hz].

    Closed form of the 2 x 2 generalised eigenproblem; broadcasts over arrays."""
    g = geometry_matrix(l1, l2)
    k = np.asarray(k, dtype=float)
    mt = np.asarray(m, dtype=float) + load
    a = k * g[..., 0, 0] / mt
    d = k * g[..., 1, 1] / J
    b2 = (k * g[..., 0, 1]) ** 2 / (mt * J)
    mean = 0.5 * (a + d)
    root = np.sqrt(0.25 * (a - d) ** 2 + b2)
    w1 = np.sqrt(mean - root)
    w2 = np.sqrt(mean + root)
    return w1 / (2.0 * np.pi), w2 / (2.0 * np.pi)


@dataclass(frozen=True)
class Mode:
    """One damped mode of the model."""

    undamped_hz: float
    """Undamped natural frequency |lambda| / 2pi [Hz]."""
    damped_hz: float
    """Damped natural frequency Im(lambda) / 2pi [Hz]."""
    damping_ratio: float
    """Modal damping ratio -Re(lambda) / |lambda| [1]."""


def damped_modes(car: CarParameters) -> list[Mode]:
    """Modes from the eigenvalues of the state matrix, ascending in undamped frequency."""
    lam = np.linalg.eigvals(state_matrix(car))
    # One eigenvalue of each conjugate pair (an overdamped mode gives two real ones; keep the slower).
    lam = sorted((v for v in lam if v.imag >= 0.0), key=abs)[:2]
    modes = []
    for value in lam:
        wn = abs(value)
        modes.append(
            Mode(
                undamped_hz=wn / (2 * np.pi),
                damped_hz=abs(value.imag) / (2 * np.pi),
                damping_ratio=-value.real / wn,
            )
        )
    return modes


def frequency_report(car: CarParameters) -> dict[str, object]:
    """All frequency figures of a design, each labelled, for JSON output."""
    f_dec = decoupled_frequencies(car.k, car.l1, car.l2, m=car.m, J=car.J, load=car.load)
    f_cpl = coupled_frequencies(car.k, car.l1, car.l2, m=car.m, J=car.J, load=car.load)
    modes = damped_modes(car)
    return {
        'decoupled': [float(f_dec[0]), float(f_dec[1])],
        'coupled': [float(f_cpl[0]), float(f_cpl[1])],
        'damped': [m.damped_hz for m in modes],
        'damping_ratio': [m.damping_ratio for m in modes],
        'note': 'decoupled: paper eq 17 (coupling term K12 neglected); coupled: undamped eigenfrequencies '
        'of K - w^2 M; damped: imaginary parts of the state-matrix eigenvalues',
    }
