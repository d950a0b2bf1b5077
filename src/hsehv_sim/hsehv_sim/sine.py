"""The paper's case, sinusoidal rail excitation (eq 13) at constant speed, by precise integration.

Many designs at once (:func:`peak_to_peak_sine`) or one design with its whole time history
(:func:`sine_response`); both step the free response with the same block powers of the transition
matrix (:func:`_block_powers`). :func:`dynamic_stiffness_solve` is the 2 x 2 frequency-response solve
that :mod:`hsehv_sim.steady` shares.

With the lower shoes at height ``v t`` and the upper shoes ``L`` above them, every shoe reads
``A sin(kappa h)`` with ``kappa = 2 pi / wavelength``, so the load is exactly sinusoidal at
``omega = kappa v`` and precise integration with the exact particular solution has no load error.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .car import KLK2, CarParameters
from .errors import InvalidParameterError
from .pim import transition_matrix
from .statespace import design_arrays, point_row, state_matrix_from

BLOCK = 128
"""Samples per block in the batch evaluation (powers T^0..T^(BLOCK-1) are kept per design)."""
CHUNK = 2048
"""Designs per chunk in the batch evaluation (keeps the block arrays in cache)."""


@dataclass
class SineSystem:
    """Matrices of the sinusoidally excited model for a flat array of D designs."""

    h: np.ndarray
    """State matrices H, (D, 4, 4)."""
    zp: np.ndarray
    """Complex amplitudes Z of the particular state, ``zp(t) = Im(Z e^{i w t})``, (D, 4)."""
    acc: np.ndarray
    """Complex amplitude P of the particular horizontal acceleration at the point, (D,)."""
    acc_row: np.ndarray
    """Row W, (D, 4): acceleration of a free (homogeneous) state e is ``W e``."""
    omega: float
    """Excitation circular frequency [rad/s]."""

    def part(self, index: slice) -> SineSystem:
        """The designs ``index`` of this system."""
        return SineSystem(
            h=self.h[index],
            zp=self.zp[index],
            acc=self.acc[index],
            acc_row=self.acc_row[index],
            omega=self.omega,
        )


def check_case(
    speed: float, wavelength: float, duration: float | None = None, dt: float | None = None
) -> None:
    """Raise InvalidParameterError for a non-physical excitation or time grid."""
    if not np.isfinite(speed) or speed == 0.0:
        raise InvalidParameterError(f'speed must be finite and non-zero, got {speed!r}')
    if not np.isfinite(wavelength) or wavelength <= 0.0:
        raise InvalidParameterError(f'wavelength must be > 0, got {wavelength!r}')
    if duration is not None and (not np.isfinite(duration) or duration <= 0.0):
        raise InvalidParameterError(f'duration must be > 0, got {duration!r}')
    if dt is not None and (not np.isfinite(dt) or dt <= 0.0 or (duration is not None and dt > duration)):
        raise InvalidParameterError(f'dt must be > 0 and <= duration, got {dt!r}')


def check_car_arrays(k, c, l1, l2, *, m, J, load=0.0) -> None:
    """Raise InvalidParameterError unless every broadcast design is physical (the checks of
    :class:`~hsehv_sim.car.CarParameters`, elementwise)."""
    for name, value, strict in (
        ('m', m, True),
        ('J', J, True),
        ('k', k, True),
        ('c', c, False),
        ('l1', l1, True),
        ('l2', l2, True),
        ('load', load, False),
    ):
        v = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(v)):
            raise InvalidParameterError(f'{name} must be finite')
        if strict and np.any(v <= 0.0):
            raise InvalidParameterError(f'{name} must be > 0')
        if not strict and np.any(v < 0.0):
            raise InvalidParameterError(f'{name} must be >= 0')


def dynamic_stiffness_solve(a00, a01, a11, q0, q1) -> tuple[np.ndarray, np.ndarray]:
    """``X = A^-1 Q`` for the symmetric 2 x 2 dynamic stiffness ``A = K - w^2 M + i w C`` in closed
    form, elementwise over arrays: returns (X0, X1) = (y, theta) amplitudes."""
    det = a00 * a11 - a01 * a01
    return (a11 * q0 - a01 * q1) / det, (a00 * q1 - a01 * q0) / det


def sine_system(
    k, c, l1, l2, *, m, J, load=0.0, speed, amplitude, amplitude_right=0.0, wavelength, point=0.0
) -> tuple[SineSystem, tuple[int, ...]]:
    """Build the flat system of all broadcast designs; returns it with the designs' shape."""
    check_car_arrays(k, c, l1, l2, m=m, J=J, load=load)
    check_case(speed, wavelength)
    shape, minv, K, C, B = design_arrays(k, c, l1, l2, m=m, J=J, load=load)
    kk = np.broadcast_to(np.asarray(k, dtype=float), shape).reshape(-1)
    cc = np.broadcast_to(np.asarray(c, dtype=float), shape).reshape(-1)
    L = np.broadcast_to(np.asarray(l1, dtype=float) + np.asarray(l2, dtype=float), shape).reshape(-1)
    minv, K, C, B = (a.reshape((-1,) + a.shape[-2:]) for a in (minv, K, C, B))
    h = state_matrix_from(minv, K, C)
    kappa = 2.0 * np.pi / wavelength
    omega = kappa * speed
    lead = np.exp(1j * kappa * L)
    u = np.stack(
        [
            amplitude * lead,
            np.full_like(lead, amplitude),
            amplitude_right * lead,
            np.full_like(lead, amplitude_right),
        ],
        axis=-1,
    )
    # Generalised force amplitude Q = B (k + i w c) U and the 2 x 2 dynamic stiffness solved in
    # closed form: X = (K - w^2 M + i w C)^-1 Q, zp = Im([X, i w X] e^{i w t}).
    q = np.einsum('dij,dj->di', B, u) * (kk + 1j * omega * cc)[:, None]
    mass = np.stack([1.0 / minv[:, 0, 0], 1.0 / minv[:, 1, 1]], axis=-1)
    a = K + 1j * omega * C
    x = np.stack(
        dynamic_stiffness_solve(
            a[:, 0, 0] - omega**2 * mass[:, 0],
            a[:, 0, 1],
            a[:, 1, 1] - omega**2 * mass[:, 1],
            q[:, 0],
            q[:, 1],
        ),
        axis=-1,
    )
    z = np.concatenate([x, 1j * omega * x], axis=-1)
    row = np.broadcast_to(point_row(point), (h.shape[0], 2))
    acc = -(omega**2) * np.einsum('dj,dj->d', row, x)
    acc_row = np.einsum('dj,dji->di', row, h[:, 2:, :])
    return SineSystem(h=h, zp=z, acc=acc, acc_row=acc_row, omega=omega), shape


def _initial_offset(system: SineSystem, start: str) -> np.ndarray:
    """e0 = z(0) - zp(0): rest start (z(0) = 0) or periodic steady state (e0 = 0)."""
    if start == 'rest':
        return -np.imag(system.zp)
    if start == 'steady':
        return np.zeros(system.zp.shape)
    raise InvalidParameterError(f"start must be 'rest' or 'steady', got {start!r}")


def _block_powers(t_matrix: np.ndarray, rows: np.ndarray, block: int) -> tuple[np.ndarray, np.ndarray]:
    """The block-power form of the free recurrence ``e[n + 1] = T e[n]``.

    ``rows`` (D, r, 4) picks r outputs of the state. Returns ``rows T^j`` for j = 0..block-1,
    (D, block, r, 4), and ``T^block`` (D, 4, 4): the outputs of block ``b`` are then
    ``(rows T^j) e[b block]`` and the next block starts at ``T^block e[b block]``.
    """
    powers = np.empty(rows.shape[:1] + (block,) + rows.shape[1:])
    row = rows.copy()
    for j in range(block):
        powers[:, j] = row
        row = row @ t_matrix
    return powers, np.linalg.matrix_power(t_matrix, block)


def _block_starts(
    t_block: np.ndarray, e0: np.ndarray, n_samples: int, block: int
) -> Iterator[tuple[int, int, np.ndarray]]:
    """Yield (first sample, samples in the block, free state e[first] (D, 4)) block by block."""
    e = e0
    for first in range(0, n_samples, block):
        yield first, min(block, n_samples - first), e
        e = np.einsum('dij,dj->di', t_block, e)


def _acceleration_blocks(
    system: SineSystem, e0: np.ndarray, n_samples: int, dt: float
) -> Iterator[tuple[int, np.ndarray]]:
    """Yield (first sample index, acceleration (D, b)) block by block, exactly as the PIM recurrence.

    z[n] = zp(t[n]) + T^n e0; the free part is advanced a block at a time with the powers of the
    precise transition matrix T, the particular part is evaluated exactly at each sample.
    """
    t_matrix = transition_matrix(system.h, dt)
    block = min(BLOCK, n_samples)
    powers, t_block = _block_powers(t_matrix, system.acc_row[:, None, :], block)
    d = system.h.shape[0]
    # Columns 0-3: W T^j (free response); 4-5: the particular part split so that, with the block's
    # first phase phi, acc_j = ... + sin(phi) g4_j + cos(phi) g5_j. One batched matmul per block.
    gen = np.empty((d, block, 6))
    gen[:, :, :4] = powers[:, :, 0, :]
    cj = np.cos(system.omega * dt * np.arange(block))[None, :]
    sj = np.sin(system.omega * dt * np.arange(block))[None, :]
    p_re = system.acc.real[:, None]
    p_im = system.acc.imag[:, None]
    gen[:, :, 4] = p_re * cj - p_im * sj
    gen[:, :, 5] = p_re * sj + p_im * cj
    state = np.empty((d, 6, 1))
    for first, b, e in _block_starts(t_block, e0, n_samples, block):
        phase = system.omega * first * dt
        state[:, :4, 0] = e
        state[:, 4, 0] = np.sin(phase)
        state[:, 5, 0] = np.cos(phase)
        yield first, np.matmul(gen[:, :b], state)[..., 0]


def peak_to_peak_sine(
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
    duration=10.0,
    dt=1.0e-3,
    start='rest',
    point=0.0,
) -> np.ndarray:
    """Max minus min of the horizontal acceleration [m/s^2] at ``point`` m above the mass centre,
    sampled every ``dt`` on [0, duration], for every broadcast design (vectorised precise integration).
    """
    check_case(speed, wavelength, duration, dt)
    n_samples = int(round(duration / dt)) + 1
    system, shape = sine_system(
        k,
        c,
        l1,
        l2,
        m=m,
        J=J,
        load=load,
        speed=speed,
        amplitude=amplitude,
        amplitude_right=amplitude_right,
        wavelength=wavelength,
        point=point,
    )
    e0 = _initial_offset(system, start)
    out = np.empty(system.h.shape[0])
    for lo in range(0, out.size, CHUNK):
        part = slice(lo, lo + CHUNK)
        sub = system.part(part)
        hi_v = np.full(sub.h.shape[0], -np.inf)
        lo_v = np.full(sub.h.shape[0], np.inf)
        for _, acc in _acceleration_blocks(sub, e0[part], n_samples, dt):
            np.maximum(hi_v, acc.max(axis=1), out=hi_v)
            np.minimum(lo_v, acc.min(axis=1), out=lo_v)
        out[part] = hi_v - lo_v
    return out.reshape(shape)


@dataclass
class SineResponse:
    """Time history of one design under the paper's excitation."""

    t: np.ndarray
    """Sample times [s], (N,)."""
    state: np.ndarray
    """[y, theta, y', theta'] at each sample [m, rad, m/s, rad/s], (N, 4)."""
    acceleration: np.ndarray
    """[y'', theta''] at each sample [m/s^2, rad/s^2], (N, 2)."""
    point_acceleration: np.ndarray
    """Horizontal acceleration at the chosen point [m/s^2], (N,)."""
    excitation: np.ndarray
    """Shoe displacements u1..u4 [m], (N, 4)."""
    omega: float
    """Excitation circular frequency [rad/s]."""


def sine_response(
    car: CarParameters,
    *,
    speed=7.0,
    amplitude=1.0e-3,
    amplitude_right=0.0,
    wavelength=5.0,
    duration=10.0,
    dt=1.0e-3,
    start='rest',
    point=0.0,
) -> SineResponse:
    """Whole time history of one design by precise integration with the exact particular solution."""
    check_case(speed, wavelength, duration, dt)
    system, _ = sine_system(
        car.k,
        car.c,
        car.l1,
        car.l2,
        m=car.m,
        J=car.J,
        load=car.load,
        speed=speed,
        amplitude=amplitude,
        amplitude_right=amplitude_right,
        wavelength=wavelength,
        point=point,
    )
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    zc = system.zp[0]
    zp = np.imag(zc[None, :] * np.exp(1j * system.omega * t)[:, None])
    # z[n] = zp(t[n]) + T^n (z[0] - zp(0)): the recurrence z[n+1] = zp[n+1] + T (z[n] - zp[n]),
    # evaluated a block at a time with the powers T^0..T^(b-1) of the precise transition matrix.
    t_matrix = transition_matrix(system.h, dt)
    block = min(BLOCK, n)
    powers, t_block = _block_powers(t_matrix, np.eye(4)[None], block)
    state = np.empty((n, 4))
    for first, b, free in _block_starts(t_block, _initial_offset(system, start), n, block):
        state[first : first + b] = zp[first : first + b] + powers[0, :b] @ free[0]
    # Accelerations from the equation of motion: z' = H z + r, r the sinusoidal load.
    phasor = np.exp(1j * system.omega * t)[:, None]
    rp = np.imag((1j * system.omega * zc - system.h[0] @ zc)[None, :] * phasor)
    deriv = state @ system.h[0].T + rp
    row = point_row(point)
    kappa = 2.0 * np.pi / wavelength
    low = speed * t
    up = low + car.L
    exc = np.stack(
        [
            amplitude * np.sin(kappa * up),
            amplitude * np.sin(kappa * low),
            amplitude_right * np.sin(kappa * up),
            amplitude_right * np.sin(kappa * low),
        ],
        axis=-1,
    )
    return SineResponse(
        t=t,
        state=state,
        acceleration=deriv[:, 2:],
        point_acceleration=deriv[:, 2:] @ row,
        excitation=exc,
        omega=system.omega,
    )
