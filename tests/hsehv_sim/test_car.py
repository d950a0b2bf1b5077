"""Car parameters and the matrices of eq 10."""

import math

import numpy as np
import pytest

from hsehv_sim.car import KLK2, CarParameters
from hsehv_sim.errors import InvalidParameterError


def test_matrices_follow_eq_10():
    car = KLK2
    g = np.array([[4.0, 2 * (3.7 - 2.8)], [2 * (3.7 - 2.8), 2 * (2.8**2 + 3.7**2)]])
    np.testing.assert_allclose(car.stiffness_matrix(), 1e5 * g)
    np.testing.assert_allclose(car.damping_matrix(), 1e3 * g)
    np.testing.assert_allclose(car.mass_matrix(), np.diag([1535.0, 8090.0]))


def test_load_adds_to_mass_only():
    car = CarParameters(m=1535, J=8090, k=1e5, c=1e3, l1=2.8, l2=3.7, load=1600)
    assert car.mass_matrix()[0, 0] == 3135
    assert car.mass_matrix()[1, 1] == 8090


def test_input_matrix_reproduces_eq_9_force_vector():
    car = KLK2
    u = np.array([1.0, 2.0, 3.0, 4.0]) * 1e-3
    ud = np.array([-1.0, 0.5, 0.25, 2.0]) * 1e-2
    q = car.input_matrix() @ (car.k * u + car.c * ud)
    q1 = sum(car.c * ud[i] + car.k * u[i] for i in range(4))
    q2 = (
        car.c * car.l2 * (ud[1] + ud[3])
        - car.c * car.l1 * (ud[0] + ud[2])
        + car.k * car.l2 * (u[1] + u[3])
        - car.k * car.l1 * (u[0] + u[2])
    )
    np.testing.assert_allclose(q, [q1, q2])


def test_shoe_distance_keeps_l2():
    car = KLK2.with_shoe_distance(6.7)
    assert car.l2 == 3.7 and math.isclose(car.l1, 3.0)


@pytest.mark.parametrize(
    'field,value,reason',
    [
        ('m', 0.0, 'm must be > 0'),
        ('J', -1.0, 'J must be > 0'),
        ('k', float('nan'), 'k must be a finite'),
        ('c', -5.0, 'c must be >= 0'),
        ('l1', 0.0, 'l1 must be > 0'),
        ('l2', float('inf'), 'l2 must be a finite'),
        ('load', -1.0, 'load must be >= 0'),
    ],
)
def test_invalid_parameters_are_rejected_with_reason(field, value, reason):
    fields = KLK2.as_dict() | {field: value}
    with pytest.raises(InvalidParameterError, match=reason):
        CarParameters(**fields)  # construction validates: an invalid car cannot exist
