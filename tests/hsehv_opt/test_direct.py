import numpy as np
import pytest

from hsehv_opt.config import OptimiserConfig
from hsehv_opt.studies.direct import direct_optimise, surrogate_vs_direct, true_reference
from hsehv_opt.workflow import run


@pytest.mark.slow
def test_direct_optimisation_and_distance():
    cfg = OptimiserConfig(generations=40, population=40, reference_grid=(101, 21, 11))
    ref = true_reference(cfg, grid=(31, 9, 5))
    assert ref[2] >= 31 * 9 * 5
    d = direct_optimise(cfg, reference=ref)
    assert d.true_evaluations == 40 * 40
    assert 0.95 < d.hv_ratio < 1.05
    # The true model's min-d1 end: softest springs, longest shoe distance, strong damping.
    assert d.chosen_x[0] == pytest.approx(2e5, rel=0.02)
    assert d.chosen_x[2] == pytest.approx(6.7, abs=0.02)
    assert d.chosen_x[1] > 3500
    res = run(cfg)
    cmp = surrogate_vs_direct(res, d, n_check=30)
    assert 0 <= cmp['chosen_distance_unit'] < 0.5
    assert abs(cmp['chosen_delta_d1_true']) < 0.02
    assert 0.9 < cmp['surrogate_front_true_hv_ratio'] < 1.05
    assert np.isfinite(cmp['surrogate_front_true_gd'])
