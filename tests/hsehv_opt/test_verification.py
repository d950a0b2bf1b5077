import numpy as np
import pytest

from hsehv_opt.objectives import TrueModel
from hsehv_opt.verification import load_sweep, rows_as_dicts
from hsehv_sim.paper import TABLE4_LOADS


def test_load_sweep_matches_single_simulations(space):
    from hsehv_sim.sine import peak_to_peak_sine

    x = np.array([2.2884e5, 4754.9, 6.7])  # the paper's eq 37 design
    rows = load_sweep(TrueModel(space), x, TABLE4_LOADS)
    assert [r.load for r in rows] == list(TABLE4_LOADS)
    for r in rows:
        assert r.d1 == pytest.approx(float(peak_to_peak_sine(x[0], x[1], 3.0, 3.7, load=r.load)))
    # Table 4's frequency rows by eq 17: 3.89 Hz empty (Table 3 prints 3.77), f2 constant 5.70 Hz.
    assert rows[0].f1_decoupled == pytest.approx(3.887, abs=1e-3)
    assert rows[-1].f1_decoupled == pytest.approx(2.72, abs=5e-3)
    assert all(r.f2_decoupled == pytest.approx(5.70, abs=5e-3) for r in rows)
    assert all(r.f1_coupled < r.f1_decoupled for r in rows)
    assert set(rows_as_dicts(rows)[0]) == {
        'load',
        'd1',
        'f1_decoupled',
        'f2_decoupled',
        'f1_coupled',
        'f2_coupled',
    }
