"""Vectorised evaluation of many designs equals the single-design integration."""

import numpy as np
import pytest

from hsehv_sim.car import CarParameters
from hsehv_sim.errors import InvalidParameterError
from hsehv_sim.sine import peak_to_peak_sine, sine_response
from hsehv_sim.steady import steady_peak_to_peak


def _designs(n, seed=3):
    rng = np.random.default_rng(seed)
    return rng.uniform(2e5, 5e5, n), rng.uniform(500, 5000, n), rng.uniform(6.4, 6.7, n)


@pytest.mark.parametrize('start', ['rest', 'steady'])
def test_batch_equals_single_design(start):
    k, c, L = _designs(7)
    load = np.array([0, 200, 400, 800, 1000, 1200, 1600.0])
    batch = peak_to_peak_sine(
        k, c, L - 3.7, 3.7, load=load, start=start, point=-1.5, amplitude_right=2e-4, duration=3.3, dt=1e-3
    )
    for i in range(7):
        car = CarParameters(m=1535, J=8090, k=k[i], c=c[i], l1=L[i] - 3.7, l2=3.7, load=load[i])
        resp = sine_response(car, start=start, point=-1.5, amplitude_right=2e-4, duration=3.3)
        acc = resp.point_acceleration
        assert batch[i] == pytest.approx(acc.max() - acc.min(), rel=1e-10)


def test_batch_spans_chunks_and_blocks():
    k, c, L = _designs(2100)  # more than one chunk of designs
    pp = peak_to_peak_sine(k, c, L - 3.7, 3.7, duration=0.5, dt=1e-3)  # 501 samples: 4 blocks
    car = CarParameters(m=1535, J=8090, k=k[-1], c=c[-1], l1=L[-1] - 3.7, l2=3.7)
    acc = sine_response(car, duration=0.5).point_acceleration
    assert pp[-1] == pytest.approx(acc.max() - acc.min(), rel=1e-10)


def test_shapes_broadcast():
    k = np.linspace(2e5, 5e5, 4)[:, None]
    c = np.linspace(500, 5000, 3)[None, :]
    assert peak_to_peak_sine(k, c, 2.8, 3.7, duration=0.2).shape == (4, 3)
    assert steady_peak_to_peak(k, c, 2.8, 3.7).shape == (4, 3)


def test_steady_closed_form_equals_sampled_steady_state():
    k, c, L = _designs(50)
    closed = steady_peak_to_peak(k, c, L - 3.7, 3.7, point=0.8, amplitude_right=5e-4)
    sampled = peak_to_peak_sine(
        k, c, L - 3.7, 3.7, point=0.8, amplitude_right=5e-4, start='steady', duration=5.0, dt=2e-4
    )
    np.testing.assert_allclose(sampled, closed, rtol=2e-5)
    assert np.all(sampled <= closed * (1 + 1e-12))


@pytest.mark.parametrize(
    'kwargs,reason',
    [
        ({'speed': 0.0}, 'speed'),
        ({'wavelength': -5.0}, 'wavelength'),
        ({'duration': 0.0}, 'duration'),
        ({'dt': 20.0}, 'dt'),
        ({'start': 'moving'}, 'start'),
        ({'m': -1.0}, 'm must be'),
    ],
)
def test_bad_arguments_are_rejected(kwargs, reason):
    with pytest.raises(InvalidParameterError, match=reason):
        peak_to_peak_sine(1e5, 1e3, 2.8, 3.7, **kwargs)
