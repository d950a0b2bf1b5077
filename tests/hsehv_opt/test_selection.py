import numpy as np
import pytest

from hsehv_opt.errors import InvalidInputError
from hsehv_opt.selection import comprehensive_values, minmax_normalise, select, validate_weight


def test_eq35_36():
    F = np.array([[0.1, -3.0], [0.2, -4.0], [0.4, -5.0]])
    N = minmax_normalise(F)
    np.testing.assert_allclose(N, [[0, 1], [1 / 3, 0.5], [1, 0]])
    mu = comprehensive_values(F, 0.6)
    np.testing.assert_allclose(mu, [0.4, 0.6 / 3 + 0.2, 0.6])
    sel = select(F, 0.6)
    assert sel.index == 0 and sel.mu == pytest.approx(0.4)
    assert select(F, 0.2).index == 2


def test_three_objectives_split_weight():
    F = np.array([[0.0, 1.0, 1.0], [1.0, 0.0, 0.0]])
    np.testing.assert_allclose(comprehensive_values(F, 0.6), [0.4, 0.6])


def test_constant_column_and_bad_weight():
    F = np.array([[0.1, -3.0], [0.2, -3.0]])
    np.testing.assert_allclose(minmax_normalise(F)[:, 1], 0.0)
    for w in (0.0, 1.0, -0.1, float('nan')):
        with pytest.raises(ValueError, match='lambda'):
            select(F, w)
        with pytest.raises(InvalidInputError, match='lambda'):
            validate_weight(w)
    with pytest.raises(ValueError, match='empty front'):
        select(np.empty((0, 2)))
