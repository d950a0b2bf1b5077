import numpy as np
import pytest

from hsehv_opt.algorithms import ALGORITHMS, GASettings, make_algorithm, run_moga
from hsehv_opt.errors import CancelledError, InvalidInputError
from hsehv_opt.indicators import hypervolume, reference_point
from hsehv_opt.problem import DesignProblem


@pytest.fixture(scope='module')
def problem(table2_surrogate, space):
    return DesignProblem(space, table2_surrogate.predict)


def test_settings_defaults_are_the_papers():
    s = GASettings()
    assert (s.algorithm, s.population, s.generations, s.crossover, s.mutation) == (
        'nsga2',
        100,
        500,
        0.8,
        0.2,
    )
    alg = make_algorithm(s, 2)
    assert alg.pop_size == 100


@pytest.mark.parametrize(
    'changes, reason',
    [
        ({'algorithm': 'ga'}, 'unknown algorithm'),
        ({'population': 3}, 'population'),
        ({'population': 1}, 'population'),
        ({'generations': 0}, 'generations'),
        ({'crossover': 1.5}, 'crossover'),
        ({'mutation': float('nan')}, 'mutation'),
        ({'seed': -1}, 'seed'),
    ],
)
def test_invalid_settings(changes, reason):
    with pytest.raises(InvalidInputError, match=reason):
        GASettings(**changes)


def test_seeded_runs_are_identical(problem):
    a = run_moga(problem, GASettings(generations=15, population=20, seed=5))
    b = run_moga(problem, GASettings(generations=15, population=20, seed=5))
    c = run_moga(problem, GASettings(generations=15, population=20, seed=6))
    np.testing.assert_array_equal(a.F, b.F)
    assert not np.array_equal(a.F, c.F)
    assert a.generations == 15 and a.evaluations == 15 * 20


@pytest.mark.slow
@pytest.mark.parametrize('name', ALGORITHMS)
def test_every_algorithm_finds_the_front(problem, name, space):
    penalised = (
        DesignProblem(space, problem.d1_fn, penalty=100.0, objective_scale=[0.08, 2.1])
        if name == 'moead'
        else problem
    )
    res = run_moga(penalised, GASettings(algorithm=name, generations=40, population=24, seed=2))
    assert len(res.F) >= 5
    assert res.F[:, 0].min() == pytest.approx(0.1549, abs=0.01)
    assert np.all(np.diff(res.F[:, 0]) >= 0) and np.all(np.diff(res.F[:, 1]) <= 0)


def test_progress_and_hypervolume_grow(problem):
    ref = np.array([0.6, -3.4])
    seen = []
    res = run_moga(
        problem,
        GASettings(generations=30, population=20),
        hypervolume=lambda F: hypervolume(F, ref),
        progress=seen.append,
    )
    assert [p.generation for p in seen] == list(range(1, 31))
    assert seen[-1].evaluations == 600
    hv = [p.hypervolume for p in seen]
    assert all(b >= a - 1e-12 for a, b in zip(hv, hv[1:]))  # archive: never decreases
    assert hv[-1] > hv[0]
    assert res.history[-1].hypervolume == pytest.approx(hypervolume(res.F, ref))


def test_cancel_stops_at_the_next_generation(problem):
    count = {'n': 0}

    def cancel():
        count['n'] += 1
        return count['n'] >= 3

    with pytest.raises(CancelledError, match='generation'):
        run_moga(problem, GASettings(generations=500, population=20), cancel=cancel)
    assert count['n'] == 3


def test_three_objectives(table2_surrogate, space):
    p = DesignProblem(space, table2_surrogate.predict, use_d3=True)
    res = run_moga(p, GASettings(generations=20, population=30))
    assert res.F.shape[1] == 3


@pytest.mark.slow
def test_array_engine_matches_pymoo_quality(problem, space):
    from hsehv_opt.indicators import dense_reference_front, generational_distance

    _, Fr = dense_reference_front(
        problem.objectives, problem.constraints, space, (201, 21, 11), densify_rounds=1
    )
    ref = reference_point(Fr)
    hr = hypervolume(Fr, ref)
    out = {}
    for engine in ('arrays', 'pymoo'):
        res = run_moga(problem, GASettings(engine=engine, generations=60, population=40, seed=4))
        out[engine] = (hypervolume(res.F, ref) / hr, generational_distance(res.F, Fr))
        assert res.evaluations == 60 * 40
    assert out['arrays'][0] > 0.995 and out['pymoo'][0] > 0.995
    assert abs(out['arrays'][0] - out['pymoo'][0]) < 0.003
    assert GASettings().resolved_engine == 'arrays'
    assert GASettings(algorithm='spea2').resolved_engine == 'pymoo'
    with pytest.raises(InvalidInputError, match='nsga2 only'):
        GASettings(algorithm='spea2', engine='arrays')


def test_array_engine_seeded_and_constraint_aware(table2_surrogate):
    from hsehv_opt.space import DesignSpace

    # Bounds reaching below the full-load 2 Hz stiffness (~1.24e5 N/m): infeasible designs exist.
    sp = DesignSpace((5e4, 500, 6.4), (5e5, 5000, 6.7))
    p = DesignProblem(sp, table2_surrogate.predict)
    a = run_moga(p, GASettings(engine='arrays', generations=40, population=30, seed=9))
    b = run_moga(p, GASettings(engine='arrays', generations=40, population=30, seed=9))
    np.testing.assert_array_equal(a.F, b.F)
    assert np.all(p.constraints(a.X) <= 0)
    assert a.X[:, 0].min() >= (4 * np.pi) ** 2 * 3135 / 4 * 0.999
