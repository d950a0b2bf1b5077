"""First-order form of the model: ``z' = H z + r(t)`` with ``z = [y, theta, y', theta']``.

Every function broadcasts over design arrays (leading axes), so one call serves many designs;
:class:`CarSystem` holds the matrices of one design.
"""

from __future__ import annotations

import numpy as np

from .car import CarParameters, geometry_matrix, shoe_input_matrix


def design_arrays(k, c, l1, l2, *, m, J, load=0.0):
    """Broadcast design parameters to one shape; returns (shape, M^-1 (..,2,2), K, C, B)."""
    k, c, l1, l2, m, J, load = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (k, c, l1, l2, m, J, load))
    )
    g = geometry_matrix(l1, l2)
    minv = np.zeros(m.shape + (2, 2))
    minv[..., 0, 0] = 1.0 / (m + load)
    minv[..., 1, 1] = 1.0 / J
    return m.shape, minv, k[..., None, None] * g, c[..., None, None] * g, shoe_input_matrix(l1, l2)


def state_matrix_from(minv: np.ndarray, K: np.ndarray, C: np.ndarray) -> np.ndarray:
    """H = [[0, I], [-M^-1 K, -M^-1 C]] (``(..., 4, 4)``)."""
    h = np.zeros(minv.shape[:-2] + (4, 4))
    h[..., 0, 2] = 1.0
    h[..., 1, 3] = 1.0
    h[..., 2:, :2] = -minv @ K
    h[..., 2:, 2:] = -minv @ C
    return h


def state_matrix(car: CarParameters) -> np.ndarray:
    """H of one design."""
    _, minv, K, C, _ = design_arrays(car.k, car.c, car.l1, car.l2, m=car.m, J=car.J, load=car.load)
    return state_matrix_from(minv, K, C)


def load_matrices(minv: np.ndarray, B: np.ndarray, k, c) -> tuple[np.ndarray, np.ndarray]:
    """(Rd, Rv), each ``(..., 4, 4)``: ``r = Rd u + Rv u'`` for shoe displacements/velocities u, u'."""
    k = np.asarray(k, dtype=float)[..., None, None]
    c = np.asarray(c, dtype=float)[..., None, None]
    mb = minv @ B
    rd = np.zeros(mb.shape[:-2] + (4, 4))
    rv = np.zeros_like(rd)
    rd[..., 2:, :] = k * mb
    rv[..., 2:, :] = c * mb
    return rd, rv


def point_row(point) -> np.ndarray:
    """Row vector picking the horizontal quantity at ``point`` m above the mass centre from [y, theta]."""
    point = np.asarray(point, dtype=float)
    row = np.empty(point.shape + (2,))
    row[..., 0] = 1.0
    row[..., 1] = -point
    return row


class CarSystem:
    """State-space matrices of one design: ``z' = H z + Rd u + Rv u' + Rf f`` (f: shoe forces)."""

    def __init__(self, car: CarParameters) -> None:
        self.car = car
        _, minv, K, C, B = design_arrays(car.k, car.c, car.l1, car.l2, m=car.m, J=car.J, load=car.load)
        self.h = state_matrix_from(minv, K, C)
        self.rd, self.rv = load_matrices(minv, B, car.k, car.c)
        self.rf = np.zeros((4, 4))
        self.rf[2:, :] = minv @ B

    def force_load(self, f: np.ndarray) -> np.ndarray:
        """State load of forces f [N] acting on the car at shoes 1-4 (+ towards +y), (..., 4):
        eq 9's Q gains [f1 + f2 + f3 + f4, l2 (f2 + f4) - l1 (f1 + f3)]."""
        return np.asarray(f, dtype=float) @ self.rf.T

    def load(self, u: np.ndarray, u_dot: np.ndarray) -> np.ndarray:
        """State load r for shoe displacements u [m] and velocities u' [m/s], (..., 4)."""
        return np.asarray(u) @ self.rd.T + np.asarray(u_dot) @ self.rv.T
