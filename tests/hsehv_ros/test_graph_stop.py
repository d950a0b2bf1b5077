"""The whole graph stopped as ``ros2 launch`` stops it, many times: every node exits 0 within 2 s.

Each round starts rail_profile, simulator, analyser, recorder, optimiser (and, in half of the
rounds, guide_controller with the simulator in lockstep) from their installed executables in one
process group (as ``ros2 launch`` does), waits until a trip is running (and, in some rounds, until
an optimisation request has been answered, or while one is running), then sends SIGINT (Ctrl-C in
the launch's terminal) or SIGTERM to the group. The rounds run in waves of graphs started together
and stopped together, each graph in a ROS domain (and a namespace) of its own, as independent
launches on one machine are: graphs in one domain would each learn of every entity of the others,
and their stops would cost what no single launch costs. A spinning process makes the machine busier
(races show under load). Every node must exit with code 0 within 2 s of the signal, the
optimiser's worker process too, and the recorder's bag must hold every message it received.

The 2 s hold for the CPU the stops usually get in this test. The spinning process measures it: the
CPU time it was given while a round's nodes stopped, against the median over all rounds. A round
whose stop window gave it less (the machine starved by other work at that moment: every node of the
round slows together) has its bound stretched by that ratio, up to 5 s, where ``ros2 launch``
escalates to SIGTERM and a stop is unclean whatever the load.

The nodes run with ``HSEHV_STOP_TRACE=1`` (:func:`hsehv_ros.entry.trace`): the test prints, per node
type, the worst stop time and when each step of the stop was reached after the signal.

A node still running after the bound gets SIGABRT, so that faulthandler (PYTHONFAULTHANDLER=1)
writes the Python stack of every thread into its log: the failure message shows where it hung; a
SIGSEGV writes the same stacks.
"""

from __future__ import annotations

import os
import re
import select
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from hsehv_bringup.graph import Graph, NodeProcess
from hsehv_bringup.launch_plan import plan

REPO = Path(__file__).resolve().parents[2]
DEFAULT_CAR = REPO / 'src' / 'hsehv_sim' / 'config' / 'simulator.yaml'

ROUNDS = int(os.environ.get('HSEHV_STOP_ROUNDS', '30'))
"""Graph stops in all (the issue asks for at least 30); HSEHV_STOP_ROUNDS runs more while hunting a race."""
PARALLEL = int(os.environ.get('HSEHV_STOP_PARALLEL', '3'))
"""Graphs started and stopped together (one wave)."""
STOP_BOUND = 2.0
"""Every node must have exited this long after the signal [s] (issue 16), on the CPU a stop usually gets."""
STOP_LIMIT = 5.0
"""The bound stretched for a starved round never exceeds this: launch's sigterm_timeout [s]."""
HANG = 15.0
"""A node still running this long after the signal is hung: its stacks are taken [s]."""
START_TIMEOUT = 180.0
"""Longest wait for a round's trip to run (or its optimisation to be answered) on a loaded machine [s]."""
TRACE = re.compile(r'^stop-trace (.+) (\d+\.\d+)$', re.MULTILINE)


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


def children(pid: int) -> list[int]:
    """Child processes of ``pid`` (the optimiser's worker)."""
    found = []
    try:
        for task in os.listdir(f'/proc/{pid}/task'):
            with open(f'/proc/{pid}/task/{task}/children') as f:
                found += [int(c) for c in f.read().split()]
    except OSError:
        pass
    return found


def alive(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


class Peer:
    """An rclpy node of this process in ``domain``, spun by a thread of its own."""

    def __init__(self, domain: int) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(f'stop_test_{domain}', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def close(self) -> None:
        import rclpy

        self.executor.shutdown()
        self.thread.join(5.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@dataclass
class Round:
    """One graph: started, brought to a state, signalled, watched until every node has exited."""

    index: int
    env: dict[str, str]
    log_dir: Path
    domain: int
    sig: signal.Signals = field(init=False)
    controller: bool = field(init=False)
    request: str = field(init=False)
    """'' (none), 'answered' (stopped after an optimisation) or 'running' (stopped during one)."""
    graph: Graph = field(init=False)
    problems: list[str] = field(default_factory=list)
    signalled: float = 0.0
    exited: dict[str, float] = field(default_factory=dict)
    workers: list[int] = field(default_factory=list)
    worker_gone: float | None = None
    up: float = 0.0
    """Seconds from the start of bring_up to the graph's being up."""
    spinner: int = 0
    """The spinning process, whose CPU time measures what the machine gives while the nodes stop."""
    spun: float = 0.0
    """Cores' worth of CPU the spinner got from the signal until every node had exited [1]."""
    _cpu0: float = 0.0
    slow: list[tuple[str, float]] = field(default_factory=list)
    """(what, seconds) of every stop longer than STOP_BOUND; judged against the round's own bound."""

    def __post_init__(self) -> None:
        i = self.index
        self.sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        self.controller = (i // 2) % 2 == 1
        self.request = ('', 'answered', '', 'running', '')[i % 5]
        self.env = dict(self.env, ROS_DOMAIN_ID=str(self.domain))
        self.graph = Graph(log_dir=self.log_dir, env=self.env, one_group=True)

    @property
    def label(self) -> str:
        what = ['lockstep' if self.controller else 'passive'] + ([self.request] if self.request else [])
        return f'round {self.index} ({self.sig.name}, {", ".join(what)})'

    def start(self) -> None:
        args = {
            'time_scale': '1',
            'travel': '30',
            'speed': '3',
            'record': 'true',
            'bag': str(self.log_dir / 'bag'),
            'wait_timeout': str(START_TIMEOUT),
        }
        if self.controller:
            args['controller'] = 'skyhook'
        for spec in plan(args, default_car=DEFAULT_CAR):
            self.graph.start_spec(spec, namespace=f'/stop{self.index}')

    def node(self, name: str) -> NodeProcess:
        return next(n for n in self.graph.nodes if n.name == name)

    def bring_up(self) -> bool:
        """Wait until the trip runs (and the optimisation is answered or running); False: a problem."""
        peer = None
        t0 = time.monotonic()
        try:
            if self.request:
                from hsehv_msgs.srv import Optimise

                peer = Peer(self.domain)
                client = peer.node.create_client(Optimise, f'/stop{self.index}/optimiser/optimise')
                if not wait_for(client.service_is_ready, START_TIMEOUT):
                    self.problems.append(f'{self.label}: no optimiser/optimise')
                    return False
                future = client.call_async(optimise_request())
                optimiser = self.node('optimiser')
                if self.request == 'running':
                    started = lambda: 'optimising (' in optimiser.output()
                    if not wait_for(started, START_TIMEOUT):
                        self.problems.append(f'{self.label}: optimisation not started\n{optimiser.output()}')
                        return False
                elif not wait_for(future.done, START_TIMEOUT):
                    self.problems.append(f'{self.label}: optimisation not answered\n{optimiser.output()}')
                    return False
                elif not future.result().success:
                    self.problems.append(f'{self.label}: optimisation failed: {future.result().message}')
                    return False
            simulator, optimiser = self.node('simulator'), self.node('optimiser')
            running = lambda: 'trip 1 (id' in simulator.output() and 'ready:' in optimiser.output()
            if not wait_for(running, START_TIMEOUT):
                self.problems.append(f'{self.label}: graph not running\n{self.node("rail_profile").output()}')
                return False
            self.workers = children(optimiser.proc.pid)
            self.up = time.monotonic() - t0
            return True
        finally:
            if peer is not None:
                peer.close()

    def signal(self) -> None:
        self._cpu0 = cpu_seconds(self.spinner)
        self.signalled = time.monotonic()
        self.graph.signal(self.sig)

    def bound(self, usual: float) -> float:
        """STOP_BOUND stretched by how much less CPU than ``usual`` the spinner got in this round's stop."""
        if self.spun <= 0 or usual <= 0:
            return STOP_BOUND
        return min(STOP_LIMIT, STOP_BOUND * max(1.0, usual / self.spun))

    def watch(self) -> None:
        """Record when each node (and the optimiser's worker) exited, up to HANG after the signal.

        One blocking poll on a pidfd per process: the moment of each exit is taken as the kernel
        reports it, not when a polling loop of this (busy) process comes round to it.
        """
        WORKER = 'optimiser worker'
        watched: dict[int, str] = {}
        for n in self.graph.nodes:
            watched[os.pidfd_open(n.proc.pid)] = n.name
        for w in self.workers:
            try:
                watched[os.pidfd_open(w)] = WORKER
            except ProcessLookupError:
                pass
        poller = select.poll()
        for fd in watched:
            poller.register(fd, select.POLLIN)
        try:
            while watched and (left := HANG - (time.monotonic() - self.signalled)) > 0:
                for fd, _ in poller.poll(left * 1000):
                    took = time.monotonic() - self.signalled
                    name = watched.pop(fd)
                    poller.unregister(fd)
                    os.close(fd)
                    if name == WORKER:
                        self.worker_gone = took if self.worker_gone is None else max(self.worker_gone, took)
                    else:
                        self.exited[name] = took
        finally:
            for fd in watched:
                os.close(fd)
        window = time.monotonic() - self.signalled
        if self.spinner and window > 0:
            self.spun = (cpu_seconds(self.spinner) - self._cpu0) / window
        if not self.workers or not any(alive(w) for w in self.workers):
            self.worker_gone = self.worker_gone or 0.0
        for n in self.graph.nodes:
            n.running()  # reaps it: its exit code

    def check(self) -> None:
        for n in self.graph.nodes:
            text = n.output()
            if n.name not in self.exited:
                stacks = native_stacks(n.proc.pid)
                n.proc.send_signal(signal.SIGABRT)  # faulthandler: the Python stacks into the log
                n.proc.wait(10.0)
                self.problems.append(f'{self.label}: {n.name} hung\n{n.output()[-6000:]}\n{stacks}')
                continue
            code = n.proc.returncode
            if code != 0:
                self.problems.append(f'{self.label}: {n.name} exit {code}\n{text[-6000:]}')
            elif self.exited[n.name] > STOP_BOUND:
                self.slow.append(
                    (f'{n.name} took {self.exited[n.name]:.2f} s ({self.steps(n.name)})', self.exited[n.name])
                )
            if 'Traceback' in text or 'Fatal Python error' in text:
                self.problems.append(f'{self.label}: {n.name} traceback\n{text[-6000:]}')
        if self.worker_gone is None or self.worker_gone > STOP_LIMIT:
            took = 'still running' if self.worker_gone is None else f'gone after {self.worker_gone:.2f} s'
            self.problems.append(
                f'{self.label}: the optimiser worker {self.workers} {took}\n{self.node("optimiser").output()}'
            )
        elif self.worker_gone > STOP_BOUND:
            self.slow.append(
                (f'the optimiser worker {self.workers} gone after {self.worker_gone:.2f} s', self.worker_gone)
            )
        recorder = self.node('recorder').output()
        closed = re.search(r'closed .* with (\d+) messages \(received (\d+)', recorder)
        if closed is None:
            self.problems.append(f'{self.label}: the recorder did not close its bag\n{recorder[-3000:]}')
        elif closed[1] != closed[2]:
            self.problems.append(f'{self.label}: the recorder lost messages: {closed[0]}')

    def steps(self, name: str) -> dict[str, float]:
        """Each stop-trace step of node ``name``: seconds after the signal."""
        return {
            step: round(float(t) - self.signalled, 3) for step, t in TRACE.findall(self.node(name).output())
        }

    def kill_left(self) -> None:
        for n in self.graph.nodes:
            if n.running():
                os.kill(n.proc.pid, signal.SIGKILL)
                n.proc.wait(5.0)
        for w in self.workers:
            if alive(w):
                os.kill(w, signal.SIGKILL)


def cpu_seconds(pid: int) -> float:
    """User and system CPU time of process ``pid`` so far [s] (0 if it is gone)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wave(rounds: list[Round]) -> None:
    """Start the graphs of ``rounds`` together, bring each up, signal each as soon as it is up (at a
    moment of its trip that differs from round to round), watch them all stop."""

    def one(r: Round) -> None:
        try:
            if not r.bring_up():
                return
            time.sleep(0.2 * (r.index % 5))  # the signal lands at different moments of the trip
            r.signal()
            r.watch()
            r.check()
        except Exception as exc:  # reported with the other rounds' problems
            r.problems.append(f'{r.label}: {type(exc).__name__}: {exc}')

    try:
        for r in rounds:
            r.start()
        threads = [threading.Thread(target=one, args=(r,)) for r in rounds]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        for r in rounds:
            r.kill_left()


def summary(rounds: list[Round]) -> str:
    """Worst stop time per node type, and the worst moment of each of its stop steps."""
    worst: dict[str, tuple[float, Round]] = {}
    steps: dict[str, dict[str, float]] = {}
    for r in rounds:
        for name, took in r.exited.items():
            if name not in worst or took > worst[name][0]:
                worst[name] = (took, r)
            for step, t in r.steps(name).items():
                steps.setdefault(name, {})[step] = max(steps.get(name, {}).get(step, -1e9), t)
        if r.worker_gone is not None and r.worker_gone > worst.get('optimiser worker', (-1.0, r))[0]:
            worst['optimiser worker'] = (r.worker_gone, r)
    lines = [f'worst stop time per node type over {len(rounds)} graph stops [s after the signal]:']
    ups = [r.up for r in rounds if r.up]
    if ups:
        lines.insert(0, f'graphs up after {min(ups):.1f} to {max(ups):.1f} s')
    for name, (took, r) in sorted(worst.items()):
        each = ', '.join(f'{s} {t:.3f}' for s, t in steps.get(name, {}).items())
        lines.append(f'  {name:<17} {took:6.3f}  ({r.label}; worst per step: {each or "no trace"})')
    return '\n'.join(lines)


@pytest.mark.ros
@pytest.mark.slow
def test_graph_stops_clean_within_2_s_every_time(ros_env_for, ros_domain, tmp_path, capsys):
    pytest.importorskip('rclpy')
    env = dict(ros_env_for, PYTHONFAULTHANDLER='1', HSEHV_STOP_TRACE='1')
    # not the test's own nor another xdist worker's (workers take ros_domain + 0..3: tests/conftest.py)
    domains = [ros_domain + 4 * slot for slot in range(1, PARALLEL + 1)]
    assert max(domains) <= 232, domains
    rounds = [Round(i, env, tmp_path / f'round{i}', domains[i % PARALLEL]) for i in range(ROUNDS)]
    busy = subprocess.Popen([sys.executable, '-c', 'while True: pass'])  # races show under load
    for r in rounds:
        r.spinner = busy.pid
    t0 = time.monotonic()
    try:
        for first in range(0, ROUNDS, PARALLEL):
            wave(rounds[first : first + PARALLEL])
    finally:
        busy.kill()
        busy.wait()
    spun = sorted(r.spun for r in rounds if r.spun > 0)
    usual = spun[len(spun) // 2] if spun else 0.0
    for r in rounds:
        bound = r.bound(usual)
        got = f'the spinner got {r.spun:.2f} of a core, usually {usual:.2f}'
        r.problems += [
            f'{r.label}: {what} (bound {bound:.2f} s: {got})' for what, took in r.slow if took > bound
        ]
    stretched = [
        f'{r.label} {r.bound(usual):.2f} s' for r in rounds if r.slow and r.bound(usual) > STOP_BOUND
    ]
    report = summary(rounds) + f'\n{ROUNDS} graph stops in {time.monotonic() - t0:.0f} s'
    low, high = (spun[0], spun[-1]) if spun else (0.0, 0.0)
    report += f'\nCPU the spinner got during the stops: {low:.2f}-{high:.2f} of a core (median {usual:.2f})'
    if stretched:
        report += '\nbounds stretched for starved rounds: ' + ', '.join(stretched)
    with capsys.disabled():
        print('\n' + report, flush=True)
    problems = [p for r in rounds for p in r.problems]
    assert not problems, f'{len(problems)} problems in {ROUNDS} rounds:\n' + '\n'.join([*problems, report])
