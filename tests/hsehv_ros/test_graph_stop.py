"""The whole graph stopped as ``ros2 launch`` stops it, many times: every node exits 0 within 2 s.

Each round starts rail_profile, simulator, analyser, recorder and optimiser from their installed
executables in one process group (as ``ros2 launch`` does), waits until a trip is running (and, in
half of the rounds, until an optimisation request has been answered), then sends SIGINT (Ctrl-C in
the launch's terminal) or SIGTERM to the group. Rounds run in a few parallel groups, each graph in
a namespace of its own, on a machine made busier by a spinning process (races show under load).

A node still running after the bound gets SIGABRT, so that faulthandler (PYTHONFAULTHANDLER=1)
writes the Python stack of every thread into its log: the failure message shows where it hung; a
SIGSEGV writes the same stacks.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from hsehv_bringup.graph import Graph
from hsehv_bringup.launch_plan import plan

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CAR = REPO / 'src' / 'hsehv_sim' / 'config' / 'simulator.yaml'

ROUNDS = int(os.environ.get('HSEHV_STOP_ROUNDS', '30'))
"""Rounds in all (the issue asks for at least 30); HSEHV_STOP_ROUNDS runs more while hunting a race."""
PARALLEL = int(os.environ.get('HSEHV_STOP_PARALLEL', '3'))
"""Graphs running at the same time."""
STOP_BOUND = 2.0
"""Every node must have exited this long after the signal [s] (issue 16)."""
HANG = 15.0
"""A node still running this long after the signal is hung: its stacks are taken [s]."""
START_TIMEOUT = 180.0
"""Longest wait for a round's trip to run (or its optimisation to be answered) on a loaded machine [s]."""


def optimise_request():
    from hsehv_msgs.srv import Optimise

    req = Optimise.Request()
    req.seed = 3
    req.population = 20
    req.generations = 20
    req.train_samples = 10
    req.test_samples = 4
    req.r2_threshold = 0.01
    return req


def wait_for(predicate, timeout: float, step: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return predicate()


def stop_times(nodes, since: float, limit: float) -> dict[str, float]:
    """Seconds from ``since`` to the exit of each node that exited within ``limit`` [s]."""
    took: dict[str, float] = {}
    while len(took) < len(nodes) and time.monotonic() - since < limit:
        for n in nodes:
            if n.name not in took and not n.running():
                took[n.name] = time.monotonic() - since
        time.sleep(0.01)
    return took


def native_stacks(pid: int) -> str:
    """Native stacks of every thread of ``pid`` (gdb), or why not."""
    gdb = shutil.which('gdb')
    if gdb is None:
        return '(no gdb for native stacks)'
    try:
        out = subprocess.run(
            [gdb, '-p', str(pid), '-batch', '-ex', 'thread apply all bt 30'],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return '(gdb timed out)'
    return '\n'.join(line for line in out.stdout.splitlines() if line.startswith(('#', 'Thread')))


def one_round(index: int, *, env: dict[str, str], log_dir: Path, node) -> list[str]:
    """Start a graph, let it run, signal its process group; the problems seen (empty: clean)."""
    sig = (signal.SIGINT, signal.SIGTERM)[index % 2]
    with_request = (index // 2) % 2 == 1
    ns = f'/stop{index}'
    specs = plan(
        {
            'time_scale': '1',
            'travel': '30',
            'speed': '3',
            'record': 'true',
            'bag': str(log_dir / 'bag'),
            'wait_timeout': str(START_TIMEOUT),
        },
        default_car=DEFAULT_CAR,
    )
    graph = Graph(log_dir=log_dir, env=env, one_group=True)
    client = None
    problems: list[str] = []
    try:
        for spec in specs:
            graph.start_spec(spec, namespace=ns)
        by_name = {n.name: n for n in graph.nodes}
        if with_request:
            from hsehv_msgs.srv import Optimise

            client = node.create_client(Optimise, f'{ns}/optimiser/optimise')
            if not wait_for(client.service_is_ready, START_TIMEOUT):
                return [f'round {index}: no {ns}/optimiser/optimise']
            future = client.call_async(optimise_request())
            if not wait_for(future.done, START_TIMEOUT):
                return [f'round {index}: optimisation not answered\n{by_name["optimiser"].output()}']
            answer = future.result()
            if not answer.success:
                return [f'round {index}: optimisation failed: {answer.message}']
        simulator, optimiser = by_name['simulator'], by_name['optimiser']
        running = lambda: 'trip 1 (id' in simulator.output() and 'ready:' in optimiser.output()
        if not wait_for(running, START_TIMEOUT):
            return [f'round {index}: graph not running\n{by_name["rail_profile"].output()}']
        time.sleep(0.2 * (index % 5))  # the signal lands at different moments of the trip
        signalled = time.monotonic()
        graph.signal(sig)
        took = stop_times(graph.nodes, signalled, HANG)
        for n in graph.nodes:
            code = n.proc.returncode
            text = n.output()
            if n.name not in took:
                stacks = native_stacks(n.proc.pid)
                n.proc.send_signal(signal.SIGABRT)  # faulthandler: the Python stacks into the log
                n.proc.wait(10.0)
                problems.append(f'round {index} ({sig.name}): {n.name} hung\n{n.output()[-6000:]}\n{stacks}')
            elif code != 0:
                problems.append(f'round {index} ({sig.name}): {n.name} exit {code}\n{text[-6000:]}')
            elif took[n.name] > STOP_BOUND:
                problems.append(f'round {index} ({sig.name}): {n.name} took {took[n.name]:.2f} s')
            if 'Traceback' in text or 'Fatal Python error' in text:
                problems.append(f'round {index} ({sig.name}): {n.name} traceback\n{text[-6000:]}')
        return problems
    finally:
        if client is not None:
            node.destroy_client(client)
        for n in graph.nodes:
            if n.running():
                os.kill(n.proc.pid, signal.SIGKILL)
                n.proc.wait(5.0)


@pytest.mark.ros
@pytest.mark.slow
def test_graph_stops_clean_within_2_s_every_time(ros_env_for, tmp_path, rclpy_node):
    env = dict(ros_env_for, PYTHONFAULTHANDLER='1')
    busy = subprocess.Popen([sys.executable, '-c', 'while True: pass'])  # races show under load
    problems: list[str] = []
    lock = threading.Lock()
    done = [0]

    def worker(first: int) -> None:
        for index in range(first, ROUNDS, PARALLEL):
            try:
                found = one_round(index, env=env, log_dir=tmp_path / f'round{index}', node=rclpy_node)
            except Exception as exc:  # reported with the other rounds' problems
                found = [f'round {index}: {type(exc).__name__}: {exc}']
            with lock:
                problems.extend(found)
                done[0] += 1

    try:
        threads = [threading.Thread(target=worker, args=(g,)) for g in range(PARALLEL)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        busy.kill()
        busy.wait()
    assert done[0] == ROUNDS
    assert not problems, f'{len(problems)} problems in {ROUNDS} rounds:\n' + '\n'.join(problems)
