from pathlib import Path

import numpy as np
import pytest

from hsehv_opt.errors import InvalidSamplesError
from hsehv_opt.samples import read_samples, write_samples
from hsehv_opt.surrogate import Surrogate


def test_roundtrip_and_fit_table2(tmp_path: Path, table2, table2_surrogate):
    p = tmp_path / 's.csv'
    write_samples(p, table2.x_si, table2.d1)
    x, y = read_samples(p)
    np.testing.assert_array_equal(x, table2.x_si)
    s = Surrogate.fit(x, y, lower=(2e5, 500, 6.4), upper=(5e5, 5000, 6.7))
    np.testing.assert_allclose(s.rsm.coefficients_si(), table2_surrogate.rsm.coefficients_si())


@pytest.mark.parametrize(
    'text, reason',
    [
        ('k,c,d1\n1,2,3\n', 'lack column'),
        ('k,c,L,d1\n' + '2e5,1000,6.5,x\n' * 12, 'non-numeric'),
        ('k,c,L,d1\n' + '2e5,1000,6.5,0.3\n' * 3, 'full quadratic'),
        ('k,c,L,d1\n' + '200,1000,6.5,0.3\n' * 12, 'kN/m'),
        ('k,c,L,d1\n' + '2e5,1000,6.5,nan\n' * 12, 'non-finite'),
    ],
)
def test_bad_files(tmp_path: Path, text, reason):
    p = tmp_path / 'bad.csv'
    p.write_text(text)
    with pytest.raises(InvalidSamplesError, match=reason):
        read_samples(p)
    with pytest.raises(InvalidSamplesError, match='cannot read'):
        read_samples(tmp_path / 'nope.csv')
