"""The whole workflow on the true model (hsehv_sim)."""

import numpy as np
import pytest

from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import CancelledError
from hsehv_opt.workflow import evaluate_design, run

QUICK = dict(generations=80, reference_grid=(151, 21, 11))


@pytest.fixture(scope='module')
def result():
    return run(OptimiserConfig(**QUICK))


@pytest.mark.slow
def test_surrogate_quality_on_the_test_set(result):
    assert len(result.x_test) == 10
    assert result.r2_test > 0.95
    assert result.r2_train >= result.r2_test
    assert result.true_evaluations >= 40 + 5
    assert result.test_max_abs_error < 0.05


def test_verified_d1_within_the_stated_error(result):
    assert np.isfinite(result.chosen_d1_verified)
    assert result.verified_error <= result.test_max_abs_error
    d = result.to_dict()
    assert d['chosen']['within_test_max_error'] is True
    assert d['chosen']['d1_verified'] == result.chosen_d1_verified


def test_chosen_is_the_min_d1_end_and_feasible(result):
    assert result.chosen_mu == pytest.approx(0.4, abs=1e-6)
    assert result.chosen_F[0] == pytest.approx(result.front_F[:, 0].min())
    assert result.config.space().contains(result.chosen_x[None]).all()
    assert [r.load for r in result.sweep] == [0.0, 400.0, 800.0, 1200.0, 1600.0]
    f1 = [r.f1_decoupled for r in result.sweep]
    assert all(b < a for a, b in zip(f1, f1[1:])) and f1[-1] > 2.0
    assert len({round(r.f2_decoupled, 9) for r in result.sweep}) == 1  # J carries no load


def test_hypervolume_close_to_reference(result):
    d = result.to_dict()
    assert 0.99 < d['hv_ratio_to_reference'] < 1.01
    assert d['reference_point'] == result.reference_point.tolist()
    assert set(d['chosen']) >= {'k_n_m', 'c_n_s_m', 'L_m', 'd1', 'd2', 'd1_verified'}
    assert {'r2_train', 'r2_test', 'coefficients'} <= set(d['surrogate'])


@pytest.mark.slow
def test_determinism_for_a_fixed_seed(result):
    again = run(OptimiserConfig(**QUICK))
    np.testing.assert_array_equal(again.front_F, result.front_F)
    np.testing.assert_array_equal(again.chosen_x, result.chosen_x)
    assert again.chosen_d1_verified == result.chosen_d1_verified
    other = run(OptimiserConfig(seed=2, **QUICK))
    assert not np.array_equal(other.x_train, result.x_train)


def test_user_samples_replace_the_lhs(result):
    res = run(OptimiserConfig(**QUICK), samples=(result.x_train, result.y_train))
    assert res.r2_train == pytest.approx(result.r2_train)


def test_cancel_and_progress_phases():
    phases = []

    def cancel():  # a few generations into the search
        return phases.count('searching') > 4

    with pytest.raises(CancelledError):
        run(OptimiserConfig(**QUICK), progress=lambda ph, p: phases.append(ph), cancel=cancel)
    assert phases[:3] == ['sampling', 'fitting', 'searching']
    assert 'done' not in phases


def test_evaluate_design(result):
    out = evaluate_design(OptimiserConfig(), [3e5, 2000.0, 6.5], surrogate=result.surrogate)
    assert out['d1_true'] > 0 and np.isfinite(out['d1_surrogate'])
    assert abs(out['d1_true'] - out['d1_surrogate']) < 0.05
    assert out['f1_coupled'] < out['f1_decoupled']
