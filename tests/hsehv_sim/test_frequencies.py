"""Natural frequencies: the paper's eq 17, coupled and damped modes."""

import numpy as np
import pytest
from scipy.linalg import eigh

from hsehv_sim.car import KLK2, CarParameters
from hsehv_sim.frequencies import coupled_frequencies, damped_modes, decoupled_frequencies, frequency_report


def test_table1_decoupled_frequencies():
    f1, f2 = decoupled_frequencies(KLK2.k, KLK2.l1, KLK2.l2, m=KLK2.m, J=KLK2.J)
    assert round(float(f1), 2) == 2.57 and round(float(f2), 2) == 3.67


def test_coupled_frequencies_match_generalised_eigenproblem():
    w2 = eigh(KLK2.stiffness_matrix(), KLK2.mass_matrix(), eigvals_only=True)
    expected = np.sqrt(w2) / (2 * np.pi)
    got = coupled_frequencies(KLK2.k, KLK2.l1, KLK2.l2, m=KLK2.m, J=KLK2.J)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    np.testing.assert_allclose(got, [2.523, 3.704], atol=5e-4)


def test_frequencies_broadcast_over_designs():
    k = np.array([2e5, 3e5, 5e5])
    f1, f2 = coupled_frequencies(k, 3.0, 3.7, m=1535, J=8090, load=np.array([0.0, 800.0, 1600.0]))
    for i in range(3):
        car = CarParameters(m=1535, J=8090, k=k[i], c=0, l1=3.0, l2=3.7, load=[0, 800, 1600][i])
        w2 = eigh(car.stiffness_matrix(), car.mass_matrix(), eigvals_only=True)
        np.testing.assert_allclose([f1[i], f2[i]], np.sqrt(w2) / (2 * np.pi), rtol=1e-12)


def test_damped_modes_tend_to_undamped_as_damping_vanishes():
    light = CarParameters(**(KLK2.as_dict() | {'c': 1e-6}))
    modes = damped_modes(light)
    np.testing.assert_allclose(
        [m.damped_hz for m in modes],
        coupled_frequencies(KLK2.k, KLK2.l1, KLK2.l2, m=KLK2.m, J=KLK2.J),
        rtol=1e-9,
    )
    heavy = damped_modes(KLK2)
    assert all(0 < m.damping_ratio < 0.2 for m in heavy)
    assert all(m.damped_hz < m.undamped_hz for m in heavy)


def test_report_labels_each_kind():
    rep = frequency_report(KLK2)
    assert set(rep) >= {'decoupled', 'coupled', 'damped', 'damping_ratio', 'note'}
    assert rep['decoupled'][0] == pytest.approx(2.569, abs=1e-3)
