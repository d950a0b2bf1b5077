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
    ta = np.asarray(a, dtype=float) / float(2**doublings)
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


class LinearLoadStepper:
    """Precomputed matrices for steps with a load linear between samples."""

    def __init__(self, h: np.ndarray, dt: float, doublings: int = DEFAULT_DOUBLINGS) -> None:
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
        mv = lambda m, v: np.einsum('...ij,...j->...i', m, v)
        b = -mv(self.h_inv, (r_next - r_now) / self.dt)
        return mv(self.t_matrix, z) + mv(self.f_matrix, b - r_now) + b * self.dt


class StreamingIntegrator:
    """Precise integration of one design under a sampled load, block by block.

    Feed the loads of consecutive samples with :meth:`push`; the very first sample only sets the
    load at the initial time. The state there is ``z0`` (rest by default) or, with
    ``start='equilibrium'``, the static equilibrium under that first load, ``z = -H^-1 r[0]``: a car
    standing at a landing rests on its displaced shoes instead of being released from y = 0. The
    state is kept between calls, so a stream cut into blocks gives exactly the same result as one
    call with all samples.
    """

    def __init__(
        self,
        h: np.ndarray,
        dt: float,
        *,
        z0: np.ndarray | None = None,
        doublings: int = DEFAULT_DOUBLINGS,
        start: str = 'rest',
    ) -> None:
        if start not in ('rest', 'equilibrium'):
            raise ValueError(f"start must be 'rest' or 'equilibrium', got {start!r}")
        self.start = start
        self.doublings = doublings
        self.stepper = LinearLoadStepper(h, dt, doublings)
        n = self.stepper.h.shape[-1]
        self.z = np.zeros(n) if z0 is None else np.asarray(z0, dtype=float).copy()
        self.r: np.ndarray | None = None
        self.steps = 0

    def push(
        self, r: np.ndarray, skipped: int = 0, held: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Advance through the samples whose loads are the rows of ``r`` (m, n).

        ``skipped`` samples missing before ``r[0]`` are bridged by one step of ``(skipped + 1) dt``
        with the load linear across the gap. ``held`` (m, n), optional: a further load held constant
        over the step that ends at each sample (e.g. actuator forces, zero-order hold); the row of
        the very first sample of a stream (no step ends there) is ignored. Without ``held`` the
        result is exactly that of the passive model. Returns (states, state derivatives), each
        (m, n); the derivatives hold ``r`` only (the left limit of a held load is the caller's).
        """
        r = np.atleast_2d(np.asarray(r, dtype=float))
        if held is not None:
            held = np.atleast_2d(np.asarray(held, dtype=float))
            if held.shape != r.shape:
                msg = f'held load must have the shape of r {r.shape}, got {held.shape}'
                raise ValueError(msg)
        m = r.shape[0]
        st = self.stepper
        states = np.empty((m, st.h.shape[-1]))
        first = 0
        if self.r is None:
            if self.start == 'equilibrium':
                self.z = -st.h_inv @ r[0]
            states[0] = self.z
            first = 1
        elif skipped > 0:
            bridge = LinearLoadStepper(st.h, st.dt * (skipped + 1), self.doublings)
            self.z = bridge.step(self.z, self.r, r[0])
            if held is not None:
                self.z = self.z - bridge.f_matrix @ held[0]
            states[0] = self.z
            first = 1
            self.steps += skipped + 1
        if first < m:
            loads = np.concatenate([r[first - 1 : first] if first else self.r[None, :], r[first:]])
            b = -(np.diff(loads, axis=0) / st.dt) @ st.h_inv.T
            forcing = (b - loads[:-1]) @ st.f_matrix.T + b * st.dt
            if held is not None:
                # constant load over a step: (T - I) H^-1 q = -F q
                forcing = forcing - held[first:] @ st.f_matrix.T
            t_matrix = st.t_matrix
            z = self.z
            for i in range(first, m):
                z = t_matrix @ z + forcing[i - first]
                states[i] = z
            self.z = z
            self.steps += m - first
        self.r = r[-1].copy()
        return states, states @ st.h.T + r
