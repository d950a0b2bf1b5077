"""Shared fixtures of the hsehv_opt tests."""

from __future__ import annotations

import numpy as np
import pytest

from hsehv_opt.space import DesignSpace
from hsehv_opt.studies.table2 import load_table2
from hsehv_opt.surrogate import Surrogate


@pytest.fixture(scope='session')
def table2():
    """Table 2 of the paper as printed."""
    return load_table2()


@pytest.fixture(scope='session')
def space():
    return DesignSpace()


@pytest.fixture(scope='session')
def table2_surrogate(table2, space):
    """Plain least-squares quadratic fitted to Table 2 (the paper's eq 31, corrected)."""
    return Surrogate.fit(table2.x_si, table2.d1, lower=space.lower, upper=space.upper)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
