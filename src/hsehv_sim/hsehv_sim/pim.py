"""Precise integration of ``z' = H z + r(t)`` (Zhong and Williams' 2^N algorithm).

``T = exp(H dt)`` is formed from the Taylor series of ``exp(H dt / 2^N) - I`` followed by N
doublings ``E <- 2E + E E``; the increment E, not I + E, is carried to keep round-off small.
Two load models are offered:

- sinusoidal load ``r(t) = Im(R e^{i w t})``: stepping with the exact particular solution,
  ``z[n+1] = zp(t[n+1]) + T (z[n] - zp(t[n]))``;
- sampled load, linear between samples: ``z[n+1] = T z[n] + (I - T) H^-1 (b - r[n]) + b dt`` with
  ``b = -H^-1 (r[n+1] - r[n]) / dt``.

All functions broadcast over leading design axes; :class:`StreamingIntegrator` keeps its state
between calls for the simulator node.
"""

from __future__ import annotations

import numpy as np

DEFAULT_DOUBLINGS = 20
TAYLOR_ORDER = 4


def expm_increment(a: np.ndarray, doublings: int = DEFAULT_DOUBLINGS) -> np.ndarray:
    """``exp(a) - I`` by the 2^N algorithm; ``a`` is ``(..., n, n)`` (already multiplied by dt)."""
    ta = np.asarray(a, dtype=float) / float(2 ** doublings)
    term = ta.copy()
    inc = ta.copy()
    for order in range(2, TAYLOR_ORDER + 1):
        term = term @ ta / order
        inc = inc + term
    for _ in range(doublings):
        inc = 2.0 * inc + inc @ inc
    return inc


def transition_matrix(h: np.ndarray, dt: float, doublings: int = DEFAULT_DOUBLINGS) -> np.ndarray:
    """``T = exp(H dt)`` by the 2^N algorithm."""
    n = h.shape[-1]
    return np.eye(n) + expm_increment(h * dt, doublings)


def sine_particular(h: np.ndarray, load: np.ndarray, omega: float) -> np.ndarray:
    """Complex amplitude Z of the particular solution ``zp = Im(Z e^{i w t})`` for load ``Im(R e^{i w t})``."""
    n = h.shape[-1]
    system = 1j * omega * np.eye(n) - h
    return np.linalg.solve(system, load[..., None])[..., 0]


def step_sine(z: np.ndarray, t_matrix: np.ndarray, zp_now: np.ndarray, zp_next: np.ndarray) -> np.ndarray:
    """One exact step under sinusoidal load (real particular states at t[n] and t[n+1])."""
    return zp_next + np.einsum('...ij,...j->...i', t_matrix, z - zp_now)


class LinearLoadStepper:
    """Precomputed matrices for steps with a load linear between samples."""

    def __init__(self, h: np.ndarray, dt: float, doublings: int = DEFAULT_DOUBLINGS):
        self.dt = float(dt)
        self.h = np.asarray(h, dtype=float)
        inc = expm_increment(self.h * self.dt, doublings)
        n = self.h.shape[-1]
        self.t_matrix = np.eye(n) + inc
        self.h_inv = np.linalg.inv(self.h)
        # (I - T) H^-1 = -E H^-1, with the increment E kept for precision.
        self.f_matrix = -inc @ self.h_inv

    def step(self, z: np.ndarray, r_now: np.ndarray, r_next: np.ndarray) -> np.ndarray:
        """State at t[n+1] from the state and the loads at t[n] and t[n+1]."""
        mv = lambda m, v: np.einsum('...ij,...j->...i', m, v)  # noqa: E731
        b = -mv(self.h_inv, (r_next - r_now) / self.dt)
        return mv(self.t_matrix, z) + mv(self.f_matrix, b - r_now) + b * self.dt

    def derivative(self, z: np.ndarray, r: np.ndarray) -> np.ndarray:
        """``z' = H z + r``: velocities and accelerations at a sample."""
        return np.einsum('...ij,...j->...i', self.h, z) + r


class StreamingIntegrator:
    """Step-by-step precise integration of one design under a sampled load.

    Feed the load at each new sample with :meth:`push`; the first push only sets the load at the
    initial time. The state starts at rest unless ``z0`` is given.
    """

    def __init__(self, h: np.ndarray, dt: float, z0: np.ndarray | None = None,
                 doublings: int = DEFAULT_DOUBLINGS):
        self.stepper = LinearLoadStepper(h, dt, doublings)
        n = self.stepper.h.shape[-1]
        self.z = np.zeros(n) if z0 is None else np.asarray(z0, dtype=float).copy()
        self.r: np.ndarray | None = None
        self.steps = 0

    def push(self, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Advance to the sample whose load is ``r``; return (state, state derivative) there."""
        r = np.asarray(r, dtype=float)
        if self.r is not None:
            self.z = self.stepper.step(self.z, self.r, r)
            self.steps += 1
        self.r = r.copy()
        return self.z, self.stepper.derivative(self.z, r)

    def reset(self, z0: np.ndarray | None = None) -> None:
        """Back to rest (or ``z0``) with no load history, for the next trip."""
        self.z = np.zeros_like(self.z) if z0 is None else np.asarray(z0, dtype=float).copy()
        self.r = None
        self.steps = 0
