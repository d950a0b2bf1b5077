"""Frequency weightings Wd and Wk (ISO 2631-1 / ISO 8041-1) and the 10 Hz motion low-pass.

The weightings are defined in the Laplace domain as H(s) = Hh Hl Ht Hs:

- Hh = s^2 / (s^2 + w1 s / Q1 + w1^2)                    band-limiting high-pass, f1 = 0.4 Hz
- Hl = w2^2 / (s^2 + w2 s / Q2 + w2^2)                   band-limiting low-pass, f2 = 100 Hz
- Ht = K (1 + s / w3) / (1 + s / (Q4 w4) + (s / w4)^2)   acceleration-velocity transition
- Hs = (s^2 + w5 s / Q5 + w5^2) / (s^2 + w6 s / Q6 + w6^2) (w6/w5)^2 ... upward step (Wk only)

Two discretisations are offered:

``apply_exact``
    For recorded data. The signal (mean removed) is zero-padded by at least ``PAD_S`` seconds, so
    that the weighting's impulse response does not wrap around, transformed with a real FFT,
    multiplied by the exact analog response H(j 2 pi f) and transformed back. This is the analog
    filter's response to the sampled, band-limited signal, without any frequency warping.

``Biquads`` / ``digital_sos``
    For live data. Each analog section is mapped to one causal biquad by the bilinear transform,
    pre-warped at the section's own corner frequency (Hh at f1, Hl at f2, Ht at f4, Hs at
    sqrt(f5 f6)). At 256 Hz the cascade meets |H| within 0.5 % from 0.1 to 16 Hz; near and above
    about 40 Hz no bilinear design follows the analog 100 Hz band limit, so use >= 512 Hz live.

The motion low-pass (boundaries, velocity, jerk) is a 2nd-order Butterworth at 10 Hz, applied
forwards and backwards (zero phase, 4th-order magnitude) to every run, live runs included: the live
analyser filters a run once it has closed, through the same analysis as a recording.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import fft as spfft, optimize, signal

from hsehv_analysis.errors import ConfigError

FloatArray = npt.NDArray[np.float64]

PAD_S = 8.0
"""Minimum zero padding of the exact weighting [s]; the 0.4 Hz high-pass has decayed by then."""

MOTION_CUTOFF_HZ = 10.0
"""Corner frequency of the motion low-pass [Hz]."""

MOTION_FILTER = 'butterworth-2 10 Hz (forward-backward, zero phase; live runs too, once closed)'
"""Description of the motion low-pass, reported with every result."""


@dataclass(frozen=True)
class WeightingParams:
    """Parameters of one ISO 8041 weighting (frequencies in Hz)."""

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float | None = None
    q5: float | None = None
    f6: float | None = None
    q6: float | None = None
    k: float = 1.0
    q1: float = 1.0 / math.sqrt(2.0)
    q2: float = 1.0 / math.sqrt(2.0)


WK = WeightingParams(
    name='Wk', f1=0.4, f2=100.0, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91, k=1.0
)
WD = WeightingParams(name='Wd', f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63, k=1.0)
WEIGHTINGS = {'Wk': WK, 'Wd': WD}
AXIS_WEIGHTING = {'x': 'Wd', 'y': 'Wd', 'z': 'Wk'}


def get_weighting(name: str) -> WeightingParams:
    """Return the weighting parameters by name ("Wd" or "Wk")."""
    try:
        return WEIGHTINGS[name]
    except KeyError:
        msg = f'unknown weighting {name!r}; expected one of {sorted(WEIGHTINGS)}'
        raise ConfigError(msg) from None


def analog_sections(params: WeightingParams) -> list[tuple[list[float], list[float], float]]:
    """Return the analog sections as (b, a, prewarp_hz); polynomials in s, highest power first."""
    w1, w2 = 2 * math.pi * params.f1, 2 * math.pi * params.f2
    w3, w4 = 2 * math.pi * params.f3, 2 * math.pi * params.f4
    sections = [
        ([1.0, 0.0, 0.0], [1.0, w1 / params.q1, w1 * w1], params.f1),
        ([0.0, 0.0, w2 * w2], [1.0, w2 / params.q2, w2 * w2], params.f2),
        (
            [0.0, params.k / w3, params.k],
            [1.0 / (w4 * w4), 1.0 / (params.q4 * w4), 1.0],
            params.f4,
        ),
    ]
    if params.f5 is not None:
        assert params.q5 is not None and params.f6 is not None and params.q6 is not None
        w5, w6 = 2 * math.pi * params.f5, 2 * math.pi * params.f6
        sections.append(
            (
                [1.0, w5 / params.q5, w5 * w5],
                [1.0, w6 / params.q6, w6 * w6],
                math.sqrt(params.f5 * params.f6),
            ),
        )
    return sections


def analog_response(freq: npt.ArrayLike, params: WeightingParams | str) -> npt.NDArray[np.complex128]:
    """Return the exact analog response H(j 2 pi f) at frequencies freq [Hz]."""
    if isinstance(params, str):
        params = get_weighting(params)
    s = 2j * np.pi * np.asarray(freq, dtype=np.float64)
    h = np.ones_like(s)
    for b, a, _ in analog_sections(params):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return h


def apply_exact(data: npt.ArrayLike, fs: float, params: WeightingParams | str) -> FloatArray:
    """Weight a recorded signal exactly in the frequency domain (zero-padded real FFT).

    Args:
        data: Samples [m/s^2], uniformly spaced.
        fs: Sample rate [Hz].
        params: Weighting or its name.

    Returns:
        Weighted signal, same length.

    """
    x = np.asarray(data, dtype=np.float64)
    n = x.size
    if n == 0:
        return x.copy()
    nfft = spfft.next_fast_len(n + int(math.ceil(PAD_S * fs)), real=True)
    spec = spfft.rfft(x - x.mean(), nfft)
    params = get_weighting(params) if isinstance(params, str) else params
    if nfft <= CACHED_NFFT:
        spec *= _exact_response(params, nfft, float(fs))
    else:
        spec *= analog_response(np.fft.rfftfreq(nfft, 1.0 / fs), params)
    return spfft.irfft(spec, nfft)[:n]


CACHED_NFFT = 65536
"""Longest transform whose response :func:`apply_exact` keeps for the next signal [1] (1 MB each; the
padded transform lengths are the few fast ones, so runs of similar length share them)."""


@functools.lru_cache(maxsize=16)
def _exact_response(params: WeightingParams, nfft: int, fs: float) -> npt.NDArray[np.complex128]:
    h = analog_response(np.fft.rfftfreq(nfft, 1.0 / fs), params)
    h.flags.writeable = False
    return h


def _bilinear_prewarped(b: list[float], a: list[float], f0: float, fs: float) -> FloatArray:
    """Map one analog biquad to a digital one, the bilinear transform pre-warped at f0."""
    w0 = 2 * math.pi * f0
    if f0 >= fs / 2:
        msg = f'section corner {f0} Hz is at or above the Nyquist frequency of {fs} Hz'
        raise ConfigError(msg)
    c = w0 / math.tan(w0 / (2 * fs))
    bz, az = signal.bilinear(b, a, fs=c / 2)
    bz = np.atleast_1d(bz)
    az = np.atleast_1d(az)
    bz = np.concatenate([np.zeros(3 - bz.size), bz]) if bz.size < 3 else bz
    az = np.concatenate([np.zeros(3 - az.size), az]) if az.size < 3 else az
    return np.concatenate([bz / az[0], az / az[0]])


def _refine_magnitude(b: list[float], a: list[float], section: FloatArray, fs: float) -> FloatArray:
    """Refine a biquad so that its magnitude follows the analog section over 0.05 Hz .. fs/12."""
    freq = np.geomspace(0.05, fs / 12, 300)
    ref = np.abs(np.polyval(b, 2j * np.pi * freq) / np.polyval(a, 2j * np.pi * freq))

    def residual(p: FloatArray) -> FloatArray:
        _, h = signal.freqz(p[:3], np.r_[1.0, p[3:]], worN=freq, fs=fs)
        return np.log(np.abs(h) / ref)

    res = optimize.least_squares(residual, np.r_[section[:3], section[4:]], x_scale='jac')
    refined = np.r_[res.x[:3], 1.0, res.x[3:]]
    stable = np.all(np.abs(np.roots(refined[3:])) < 1.0)
    better = np.max(np.abs(residual(res.x))) < np.max(np.abs(residual(np.r_[section[:3], section[4:]])))
    return refined if stable and better else section


@functools.lru_cache(maxsize=32)
def _digital_sos_cached(name: str, fs: float) -> tuple[tuple[float, ...], ...]:
    params = get_weighting(name)
    sections = []
    for index, (b, a, corner) in enumerate(analog_sections(params)):
        if corner >= 0.45 * fs:
            # The band-limiting low-pass cannot be represented below Nyquist: leave it out.
            continue
        section = _bilinear_prewarped(b, a, corner, fs)
        if index >= 2:
            section = _refine_magnitude(b, a, section, fs)
        sections.append(tuple(section))
    return tuple(sections)


def digital_sos(params: WeightingParams | str, fs: float) -> FloatArray:
    """Return the causal biquad cascade of a weighting at fs as a scipy sos array."""
    name = params if isinstance(params, str) else params.name
    return np.array(_digital_sos_cached(name, float(fs)))


def motion_sos(fs: float, cutoff: float = MOTION_CUTOFF_HZ) -> FloatArray:
    """Return the 2nd-order Butterworth motion low-pass as sos (designed once per rate and cutoff)."""
    return np.array(_motion_sos_cached(float(fs), float(cutoff)))


@functools.lru_cache(maxsize=32)
def _motion_sos_cached(fs: float, cutoff: float) -> tuple[tuple[float, ...], ...]:
    sos = signal.butter(2, cutoff, btype='low', fs=fs, output='sos')
    return tuple(tuple(float(v) for v in row) for row in sos)


def motion_lowpass(data: npt.ArrayLike, fs: float, cutoff: float = MOTION_CUTOFF_HZ) -> FloatArray:
    """Low-pass recorded acceleration at cutoff with zero phase (forward-backward)."""
    x = np.asarray(data, dtype=np.float64)
    if x.size < 16:
        return x.copy()
    return signal.sosfiltfilt(motion_sos(fs, cutoff), x, padtype='odd', padlen=min(x.size - 1, int(fs)))


class Biquads:
    """Causal streaming filter: a biquad cascade with persistent state."""

    def __init__(self, sos: FloatArray) -> None:
        """Initialise with a sos array, state at rest."""
        self.sos = np.asarray(sos, dtype=np.float64)
        self.zi = np.zeros((self.sos.shape[0], 2))

    @classmethod
    def weighting(cls, params: WeightingParams | str, fs: float) -> Biquads:
        """Return the live filter of a weighting."""
        return cls(digital_sos(params, fs))

    def __call__(self, chunk: npt.ArrayLike) -> FloatArray:
        """Filter the next chunk of samples."""
        y, self.zi = signal.sosfilt(self.sos, np.asarray(chunk, dtype=np.float64), zi=self.zi)
        return y


def digital_response(
    params: WeightingParams | str, fs: float, freq: npt.ArrayLike
) -> npt.NDArray[np.complex128]:
    """Return the response of the live cascade at frequencies freq [Hz]."""
    _, h = signal.freqz_sos(digital_sos(params, fs), worN=np.asarray(freq, dtype=np.float64), fs=fs)
    return h
