"""The process wrapper the study and the test fixtures share: output to a log, SIGINT then SIGKILL."""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from hsehv_bringup.graph import Graph, NodeProcess
from hsehv_bringup.report import unweighted_pkpk

CHILD = """
import signal, sys, time
{handler}
print('ready', flush=True)
while True:
    time.sleep(0.05)
"""


def _start(tmp_path: Path, handler: str, name: str = 'child') -> NodeProcess:
    node = NodeProcess(
        name, [sys.executable, '-c', CHILD.format(handler=handler)], env={}, log=tmp_path / f'{name}.log'
    )
    end = time.monotonic() + 60.0
    while 'ready' not in node.output():  # the child has installed its handler
        assert node.running() and time.monotonic() < end, node.output()
        time.sleep(0.02)
    return node


def test_stop_ends_a_node_with_sigint(tmp_path):
    handler = "signal.signal(signal.SIGINT, lambda *a: (print('bye', flush=True), sys.exit(0)))"
    node = _start(tmp_path, handler)
    assert node.stop() == 0
    assert not node.running()
    assert node.output().split() == ['ready', 'bye']


def test_stop_kills_a_node_that_ignores_sigint(tmp_path):
    node = _start(tmp_path, 'signal.signal(signal.SIGINT, signal.SIG_IGN)')
    assert node.stop(timeout=0.5) == -signal.SIGKILL


def test_graph_names_the_nodes_it_had_to_kill(tmp_path):
    graph = Graph(log_dir=tmp_path)
    graph.nodes += [
        _start(tmp_path, 'signal.signal(signal.SIGINT, lambda *a: sys.exit(0))', 'polite'),
        _start(tmp_path, 'signal.signal(signal.SIGINT, signal.SIG_IGN)', 'stubborn'),
    ]
    assert graph.stop_all(timeout=0.5) == [f'stubborn (exit {-signal.SIGKILL})']
    assert not any(n.running() for n in graph.nodes)


def test_unweighted_pkpk_is_max_minus_min_between_boundaries_1_and_2():
    class Rq:
        boundary_times = (0.0, 1.0, 3.0, 4.0)

    t = np.linspace(0.0, 4.0, 401)
    y = np.sin(2 * np.pi * t) * (t + 1.0)
    trip = {'state': {'trip_time': t, 'floor_acceleration': y}}
    window = (t >= 1.0) & (t <= 3.0)
    assert unweighted_pkpk(trip, Rq()) == pytest.approx(y[window].max() - y[window].min())
    Rq.boundary_times = (0.0, 5.0, 6.0, 7.0)
    assert np.isnan(unweighted_pkpk(trip, Rq()))
