import numpy as np
import pytest

from hsehv_opt.errors import InvalidInputError
from hsehv_opt.objectives import SimulationSettings, TrueModel, frequency_constraints, natural_frequencies
from hsehv_opt.space import DesignSpace


def test_table1_frequencies():
    # Table 1 design: k = 1e5 N/m, L = 6.5 m -> eq 17 gives 2.569 / 3.672 Hz.
    sp = DesignSpace((5e4, 500, 6.4), (5e5, 5000, 6.7))
    f1, f2 = natural_frequencies(np.array([[1e5, 1000.0, 6.5]]), sp)
    assert f1[0] == pytest.approx(2.569, abs=1e-3) and f2[0] == pytest.approx(3.672, abs=1e-3)


def test_decoupled_matches_simulator_and_coupled_option():
    from hsehv_sim.car import KLK2
    from hsehv_sim.frequencies import coupled_frequencies, decoupled_frequencies

    sp = DesignSpace()
    x = np.array([[2.2884e5, 4754.9, 6.7], [4e5, 1000, 6.45]])
    for load in (0.0, 1600.0):
        ours = natural_frequencies(x, sp, load=load)
        ref = decoupled_frequencies(x[:, 0], x[:, 2] - 3.7, 3.7, m=KLK2.m, J=KLK2.J, load=load)
        np.testing.assert_allclose(ours, ref)
        cpl = natural_frequencies(x, sp, load=load, coupled=True)
        np.testing.assert_allclose(
            cpl, coupled_frequencies(x[:, 0], x[:, 2] - 3.7, 3.7, m=KLK2.m, J=KLK2.J, load=load)
        )
    f1, f2 = natural_frequencies(np.array([[1e5, 1000.0, 6.5]]), sp, coupled=True)
    assert f1[0] == pytest.approx(2.523, abs=1e-3) and f2[0] == pytest.approx(3.704, abs=1e-3)


def test_constraints_sign():
    sp = DesignSpace((5e4, 500, 6.4), (5e5, 5000, 6.7))
    # f1 at full load (3135 kg) crosses 2 Hz at k = (4 pi)^2 * 3135 / 4 ~ 1.2376e5 N/m.
    k_star = (4 * np.pi) ** 2 * 3135.0 / 4.0
    g = frequency_constraints(
        np.array([[k_star * 0.99, 1000, 6.5], [k_star * 1.01, 1000, 6.5]]), sp, threshold=2.0
    )
    assert g[0, 0] > 0 > g[1, 0]
    assert np.all(g[:, 1] < 0)
    g3 = frequency_constraints(np.array([[k_star * 1.01, 1000, 6.5]]), sp, threshold=3.0)
    assert g3[0, 0] > 0


def test_bad_objective_and_settings(space):
    with pytest.raises(InvalidInputError, match='unknown objective'):
        TrueModel(space, 'rms')
    with pytest.raises(InvalidInputError, match='start'):
        SimulationSettings(start='middle')
    with pytest.raises(InvalidInputError, match='dt'):
        SimulationSettings(dt=0.0)


def test_true_model_batch_and_trends(space):
    m = TrueModel(space)
    x = np.array([[3e5, 1000.0, 6.55], [3e5, 4000.0, 6.55], [3e5, 2500.0, 6.4], [3e5, 2500.0, 6.7]])
    d1 = m.d1(x)
    assert m.evaluations == 4 and np.all(d1 > 0)
    assert d1[1] < d1[0]  # damping helps (Fig 7b)
    from hsehv_sim.sine import peak_to_peak_sine

    np.testing.assert_allclose(d1[0], peak_to_peak_sine(3e5, 1000.0, 2.85, 3.7))
    st = TrueModel(space, 'steady_pp').d1(x)
    assert np.all(st > 0) and np.all(np.isfinite(st))
    assert 'from rest' in m.note and 'dt = 0.001 s' in m.note


def test_iso_objectives_agree_with_the_steady_state(space):
    # At 1.4 Hz the Wd weighting is close to 1, so the ISO figures of the cruise approach the
    # closed-form steady peak-to-peak.
    x = np.array([[3e5, 2000.0, 6.5], [2e5, 5000.0, 6.7]])
    steady = TrueModel(space, 'steady_pp').d1(x)
    mx = TrueModel(space, 'iso_max_pp').d1(x)
    a95 = TrueModel(space, 'iso_a95').d1(x)
    np.testing.assert_allclose(mx, steady, rtol=0.15)
    assert np.all(a95 <= mx + 1e-12) and np.all(a95 > 0.5 * mx)
    assert 'trip travel = 200 m' in TrueModel(space, 'iso_a95').note


@pytest.mark.slow
def test_iso_workflow_runs():
    from hsehv_opt.config import OptimiserConfig
    from hsehv_opt.workflow import run

    res = run(
        OptimiserConfig(
            objective='iso_a95',
            train_samples=12,
            test_samples=4,
            generations=10,
            population=20,
            max_refine=0,
            verify_loads=(0.0,),
            reference_grid=(41, 11, 5),
        )
    )
    assert res.r2_train > 0.9 and np.isfinite(res.chosen_d1_verified)
    assert res.true_evaluations == 12 + 4 + 1
