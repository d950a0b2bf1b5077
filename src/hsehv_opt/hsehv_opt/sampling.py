"""Latin hypercube samples of the design space (scipy.stats.qmc, seeded)."""

from __future__ import annotations

import numpy as np
from scipy.stats import qmc

from hsehv_opt.errors import InvalidInputError
from hsehv_opt.space import DesignSpace


def latin_hypercube(
    space: DesignSpace, n: int, seed: int | np.random.Generator | None = 0, *, scramble: bool = True
) -> np.ndarray:
    """``n`` LHS designs in SI units, shape (n, 3), one sample per stratum of every variable."""
    if int(n) != n or n < 1:
        raise InvalidInputError(f'sample count must be a positive integer, got {n!r}')
    sampler = qmc.LatinHypercube(d=3, scramble=scramble, rng=np.random.default_rng(seed))
    return space.from_unit(sampler.random(int(n)))


def train_test_designs(
    space: DesignSpace, n_train: int, n_test: int, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Two independent Latin hypercubes (training, test) drawn from child seeds of ``seed``."""
    s_train, s_test = np.random.SeedSequence(int(seed)).spawn(2)
    train = latin_hypercube(space, n_train, np.random.default_rng(s_train))
    test = latin_hypercube(space, n_test, np.random.default_rng(s_test)) if n_test > 0 else np.empty((0, 3))
    return train, test


def refine_designs(space: DesignSpace, n: int, seed: int, iteration: int) -> np.ndarray:
    """Extra LHS designs for refine iteration ``iteration`` (its own child seed)."""
    ss = np.random.SeedSequence([int(seed), 1000 + int(iteration)])
    return latin_hypercube(space, n, np.random.default_rng(ss))
