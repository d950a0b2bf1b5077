import numpy as np
import pytest

from hsehv_opt.errors import InvalidDesignSpaceError, InvalidInputError
from hsehv_opt.space import DesignSpace, FixedParameters, check_designs, from_paper_units, to_paper_units


def test_default_is_eq23_in_si():
    s = DesignSpace()
    assert s.lower == (2e5, 500.0, 6.4) and s.upper == (5e5, 5000.0, 6.7)
    assert s.fixed.l2 == 3.7 and s.fixed.m == 1535.0 and s.fixed.rated_load == 1600.0


@pytest.mark.parametrize(
    'lower, upper, reason',
    [
        ((5e5, 500, 6.4), (2e5, 5000, 6.7), 'reversed'),
        ((2e5, 500, 6.4), (2e5, 5000, 6.7), 'empty'),
        ((2e5, float('nan'), 6.4), (5e5, 5000, 6.7), 'finite'),
        ((2e5, 500, 3.0), (5e5, 5000, 6.7), 'l2'),
        ((-1.0, 500, 6.4), (5e5, 5000, 6.7), '> 0'),
        ((2e5, 500), (5e5, 5000), '3 values'),
    ],
)
def test_invalid_bounds_raise_with_reason(lower, upper, reason):
    with pytest.raises(InvalidDesignSpaceError, match=reason):
        DesignSpace(lower, upper)
    assert issubclass(InvalidDesignSpaceError, ValueError)
    assert issubclass(InvalidDesignSpaceError, InvalidInputError)


def test_invalid_fixed_parameters():
    with pytest.raises(InvalidDesignSpaceError, match='m must'):
        DesignSpace(fixed=FixedParameters(m=0.0))
    with pytest.raises(InvalidDesignSpaceError, match='rated_load'):
        DesignSpace(fixed=FixedParameters(rated_load=-1.0))


def test_unit_maps_and_paper_units():
    s = DesignSpace()
    x = np.array([[3.5e5, 2750.0, 6.55]])
    np.testing.assert_allclose(s.to_unit(x), [[0.5, 0.5, 0.5]])
    np.testing.assert_allclose(s.from_unit(s.to_unit(x)), x)
    np.testing.assert_allclose(to_paper_units(x), [[350.0, 2750.0, 6.55]])
    np.testing.assert_allclose(from_paper_units(to_paper_units(x)), x)
    assert s.contains(x).all() and not s.contains(x * 2).any()


def test_check_designs():
    with pytest.raises(InvalidDesignSpaceError):
        check_designs(np.ones((2, 2)))
    with pytest.raises(InvalidDesignSpaceError, match='non-finite'):
        check_designs([[1.0, np.inf, 1.0]])
