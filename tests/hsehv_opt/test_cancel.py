"""Cancelling the workflow in every phase, the worker-process true model, and result sanity."""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import CancelledError, InvalidInputError
from hsehv_opt.evaluation import ChunkedModel, WorkerProcess
from hsehv_opt.objectives import TrueModel
from hsehv_opt.workflow import check_work, run, samples_per_design

QUICK = dict(generations=20, population=20, reference_grid=(151, 21, 11))


class CancelIn:
    """cancel() that turns true once the progress hook has reported ``phase``."""

    def __init__(self, phase: str) -> None:
        self.phase = phase
        self.armed = False
        self.phases: list[str] = []

    def hook(self, phase: str, prog) -> None:
        self.phases.append(phase)
        if phase == self.phase:
            self.armed = True

    def __call__(self) -> bool:
        return self.armed


@pytest.mark.parametrize('phase', ['sampling', 'fitting', 'searching', 'verifying'])
def test_cancel_takes_effect_inside_every_phase(phase):
    cancel = CancelIn(phase)
    with pytest.raises(CancelledError) as info:
        run(OptimiserConfig(**QUICK), progress=cancel.hook, cancel=cancel)
    assert f'cancelled while {phase}' in str(info.value)
    assert cancel.phases[-1] == phase  # stopped in that phase, before the next one began


@pytest.mark.slow
def test_worker_process_is_killed_by_a_cancel_and_gives_the_in_process_values():
    cfg = OptimiserConfig(objective='iso_max_pp', trip_travel=300.0)
    model = TrueModel(cfg.space(), cfg.objective, cfg.simulation())
    x = np.array([[3e5, 1000.0, 6.5], [4e5, 2000.0, 6.6]])
    worker = WorkerProcess()
    try:
        chunked = ChunkedModel(model, lambda: None, samples_per_design(cfg), evaluator=worker)
        np.testing.assert_array_equal(chunked.d1(x), model.d1(x))
        assert chunked.evaluations == 2
        stop = threading.Event()

        def check() -> None:
            if stop.is_set():
                raise CancelledError('cancelled while sampling')

        # A cancel inside one long evaluation kills the worker (the whole batch is one chunk here, so
        # the cancel cannot fall between chunks, where the worker is idle and is kept warm).
        proc = worker._proc
        t0 = time.monotonic()
        with pytest.raises(CancelledError):
            worker.evaluate(model, np.repeat(x, 200, axis=0), 0.0, lambda: time.monotonic() - t0 > 0.3)
        print(f'[cancel] worker process killed {time.monotonic() - t0 - 0.3:.3f} s after the request')
        assert proc.poll() is not None  # killed
        # Through ChunkedModel: the caller's message, and the evaluation stops early.
        slow = ChunkedModel(model, check, samples_per_design(cfg), evaluator=worker)
        threading.Timer(0.3, stop.set).start()
        with pytest.raises(CancelledError, match='while sampling'):
            slow.d1(np.repeat(x, 200, axis=0))
        assert slow.evaluations < 400
        again = ChunkedModel(model, lambda: None, samples_per_design(cfg), evaluator=worker)
        np.testing.assert_array_equal(again.d1(x[:1]), model.d1(x[:1]))  # a new worker
    finally:
        worker.close()


def test_too_large_a_simulation_per_design_is_refused():
    with pytest.raises(InvalidInputError, match='samples'):
        check_work(OptimiserConfig(objective='iso_max_pp', trip_travel=5000.0, trip_dt=1e-4))
    with pytest.raises(InvalidInputError, match='duration / dt'):
        check_work(OptimiserConfig(duration=1000.0, dt=1e-3))
    check_work(OptimiserConfig(objective='iso_max_pp'))


@pytest.fixture(scope='module')
def result():
    return run(OptimiserConfig(**QUICK))


def test_a_good_result_has_no_problems(result):
    assert result.problems() == []


@pytest.mark.parametrize(
    ('change', 'needle'),
    [
        (lambda r: dict(chosen_F=np.array([-0.5, r.chosen_F[1]])), 'negative d1'),
        (lambda r: dict(front_F=np.vstack([r.front_F, [[np.nan, -3.0]]])), 'non-finite'),
        (lambda r: dict(r2_test=0.3), 'far below the threshold'),
        (lambda r: dict(r2_test=float('nan')), 'R^2 is not finite'),
        (lambda r: dict(chosen_d1_verified=float('nan')), 'true-model d1'),
    ],
)
def test_nonsensical_results_are_named(result, change, needle):
    bad = dataclasses.replace(result, **change(result))
    assert any(needle in p for p in bad.problems()), bad.problems()
