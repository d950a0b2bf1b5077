"""The paper's numbers: Table 1, Table 2 frequencies (with the misprinted row) and Section 3 trends."""

import numpy as np
import pytest

from hsehv_sim import paper
from hsehv_sim.car import KLK2
from hsehv_sim.frequencies import decoupled_frequencies
from hsehv_sim.sine import peak_to_peak_sine

T2 = np.array(paper.TABLE2)


def _d2_d3():
    k, L = T2[:, 0] * 1e3, T2[:, 2]  # x1 is printed in kN/m
    f1, f2 = decoupled_frequencies(k, L - KLK2.l2, KLK2.l2, m=KLK2.m, J=KLK2.J)
    return -f1, -f2


def test_table1_frequencies():
    f1, f2 = decoupled_frequencies(KLK2.k, KLK2.l1, KLK2.l2, m=KLK2.m, J=KLK2.J)
    assert (round(float(f1), 2), round(float(f2), 2)) == paper.TABLE1_FREQUENCIES_HZ


@pytest.mark.parametrize('row', range(1, 31))
def test_table2_frequencies(row):
    d2, d3 = _d2_d3()
    assert round(float(d2[row - 1]), 2) == pytest.approx(T2[row - 1, 4], abs=0.011)
    if row == paper.TABLE2_MISPRINTED_D3_ROW:
        assert round(float(d3[row - 1]), 2) == -5.82  # printed -5.92
        assert abs(d3[row - 1] - T2[row - 1, 5]) > 0.09
    else:
        assert round(float(d3[row - 1]), 2) == pytest.approx(T2[row - 1, 5], abs=0.011)


def test_eq32_linear_relation_between_d2_and_d3():
    d2, d3 = _d2_d3()
    p1, p2 = np.polyfit(d2, d3, 1)
    assert p1 == pytest.approx(1.431, abs=0.01) and p2 == pytest.approx(-0.0423, abs=0.05)


def _pp(**kw):
    args = dict(k=KLK2.k, c=KLK2.c, l1=KLK2.l1, l2=KLK2.l2)
    extra = {}
    for key, value in kw.items():
        (args if key in args else extra)[key] = value
    return float(
        peak_to_peak_sine(args['k'], args['c'], args['l1'], args['l2'], m=KLK2.m, **({'J': KLK2.J} | extra))
    )


def test_peak_to_peak_rises_with_speed():
    pp = [_pp(speed=v) for v in (1.0, 3.0, 5.0, 7.0)]
    assert np.all(np.diff(pp) > 0)


def test_peak_to_peak_falls_with_damping():
    pp = [_pp(c=c) for c in (500.0, 1000.0, 2000.0, 5000.0)]
    assert np.all(np.diff(pp) < 0)


def test_peak_to_peak_falls_with_shoe_distance():
    pp = [_pp(l1=L - KLK2.l2) for L in (6.3, 6.4, 6.5, 6.6, 6.7)]
    assert np.all(np.diff(pp) < 0)


def test_inertia_matters_little():
    low, high = _pp(J=4000.0), _pp(J=12000.0)
    assert 0 < (high - low) / low < 0.15  # the paper: +9.5 % for J 4000 -> 12000


def test_peak_to_peak_rises_with_stiffness():
    pp = [_pp(k=k) for k in (1e5, 2e5, 3e5, 5e5)]
    assert np.all(np.diff(pp) > 0)
