"""Every node stops cleanly: SIGINT or SIGTERM sent twice to its process group, idle and busy.

A terminal's Ctrl-C under ``ros2 launch`` reaches the whole process group, and launch then signals
each node again, so every node gets the signal twice. Each case starts the node (and what keeps it
busy) from the installed executables over DDS, signals the node's own process group twice with
``os.killpg`` and asserts exit code 0 and no ``Traceback`` in its output. The time from the first
signal to the exit is printed (``-s``); the bound of 2 s is a requirement measured here, not
asserted, because timings on a shared machine are noisy.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

rclpy = pytest.importorskip('rclpy')

TRIP = ['-p', 'motion.travel:=200.0', '-p', 'time_scale:=4.0', '-p', 'motion.dwell:=0.5']
"""A trip long enough that the nodes are still streaming when the signal arrives."""


class Proc:
    """A node in its own process group (as under a terminal or launch), output to a file."""

    def __init__(self, path: Path, args: list[str], env: dict[str, str], log: Path):
        self.name = path.name
        self.log = log
        handle = open(log, 'w')
        self.proc = subprocess.Popen(
            [str(path), '--ros-args', *args],
            env=env,
            stdout=handle,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        handle.close()

    def output(self) -> str:
        return self.log.read_text()

    def signal_twice(self, sig: int) -> float:
        """Signal the process group twice, 50 ms apart; return the seconds until the exit."""
        t0 = time.monotonic()
        os.killpg(self.proc.pid, sig)
        time.sleep(0.05)
        try:
            os.killpg(self.proc.pid, sig)
        except ProcessLookupError:
            pass  # already gone after the first signal
        try:
            self.proc.wait(30.0)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(5.0)
            pytest.fail(
                f'{self.name} did not exit within 30 s of {signal.Signals(sig).name}:\n'
                f'{self.output()[-3000:]}'
            )
        return time.monotonic() - t0

    def kill(self) -> None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.proc.wait(5.0)


@pytest.fixture
def procs(ros_env_for, tmp_path, executable):
    started: list[Proc] = []

    def start(package: str, exe: str, *args: str) -> Proc:
        p = Proc(executable(package, exe), list(args), ros_env_for, tmp_path / f'{exe}-{len(started)}.log')
        started.append(p)
        return p

    yield start
    for p in started:
        p.kill()


def _counter(node, msg_type, topic: str, qos):
    box = {'n': 0}

    def on_msg(_msg) -> None:
        box['n'] += 1

    node.create_subscription(msg_type, topic, on_msg, qos)
    return box


def _stream(procs, rclpy_node, *, analyser: bool = False, recorder_out: Path | None = None):
    """simulator + rail_profile streaming a long trip; returns (simulator, rail_profile, counts)."""
    from hsehv_msgs.msg import ShoeExcitation
    from sensor_msgs.msg import Imu

    from hsehv_ros.qos import STREAM_QOS

    imu = _counter(rclpy_node, Imu, 'car/imu', STREAM_QOS)
    exc = _counter(rclpy_node, ShoeExcitation, 'shoe_excitation', STREAM_QOS)
    sim = procs('hsehv_sim', 'simulator')
    wait = ['shoe_excitation=2', 'car/imu=1']
    extra = []
    if analyser:
        extra.append(procs('hsehv_analysis', 'analyser'))
        wait = ['shoe_excitation=2', 'car/imu=2']
    if recorder_out is not None:
        extra.append(
            procs(
                'hsehv_analysis',
                'recorder',
                '-p',
                'topics:=[car/imu, car/state]',
                '-p',
                f'output:={recorder_out}',
            )
        )
        wait = ['shoe_excitation=2', f'car/imu={2 + analyser}', 'car/state=1']
    assert rclpy_node.spin_until(
        lambda: (
            rclpy_node.count_subscribers('/shoe_excitation') >= 2
            and rclpy_node.count_subscribers('/car/imu') >= 1 + len(extra)
        ),
        30.0,
    ), sim.output()
    # `wait_for` is the rail_profile parameter this branch adds; the older wait_for_subscribers
    # counted shoe_excitation only
    rail = procs(
        'hsehv_sim',
        'rail_profile',
        *TRIP,
        '-p',
        f'wait_for:=[{", ".join(wait)}]',
        '-p',
        'wait_for_subscribers:=2',
    )
    assert rclpy_node.spin_until(lambda: imu['n'] > 500 and exc['n'] > 50, 60.0), (
        sim.output()[-2000:] + rail.output()[-2000:]
    )
    return sim, rail, extra, imu


def _assert_clean(p: Proc, elapsed: float, case: str) -> None:
    out = p.output()
    print(f'[signals] {case}: exit {p.proc.returncode} after {elapsed:.2f} s')
    assert p.proc.returncode == 0, f'{case}: exit {p.proc.returncode}\n{out[-3000:]}'
    assert 'Traceback' not in out, f'{case}:\n{out[-3000:]}'
    assert 'process has died' not in out


IDLE = [
    ('hsehv_sim', 'rail_profile', ['-p', 'auto_start:=false']),
    ('hsehv_sim', 'simulator', []),
    ('hsehv_analysis', 'analyser', []),
    ('hsehv_analysis', 'recorder', ['-p', 'output:=OUT']),
    ('hsehv_opt', 'optimiser', []),
    ('hsehv_control', 'guide_controller', []),
]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
@pytest.mark.parametrize('package,exe,args', IDLE, ids=[c[1] for c in IDLE])
def test_idle_node_stops_cleanly(procs, rclpy_node, tmp_path, package, exe, args, sig):
    args = [a.replace('OUT', str(tmp_path / 'bag')) for a in args]
    p = procs(package, exe, *args)
    name = f'/{exe}'
    assert rclpy_node.spin_until(lambda: name in [f'/{n}' for n in rclpy_node.get_node_names()], 30.0), (
        p.output()
    )
    time.sleep(0.3)  # the node is idle in spin now
    _assert_clean(p, p.signal_twice(sig), f'{exe} idle, {signal.Signals(sig).name} x2')


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
def test_rail_profile_stops_cleanly_while_publishing(procs, rclpy_node, sig):
    sim, rail, _, _ = _stream(procs, rclpy_node)
    _assert_clean(rail, rail.signal_twice(sig), f'rail_profile publishing, {signal.Signals(sig).name} x2')
    assert sim.proc.poll() is None


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
def test_simulator_stops_cleanly_during_intake(procs, rclpy_node, sig):
    sim, rail, _, _ = _stream(procs, rclpy_node)
    _assert_clean(sim, sim.signal_twice(sig), f'simulator in intake, {signal.Signals(sig).name} x2')
    assert rail.proc.poll() is None


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
def test_guide_controller_and_active_simulator_stop_cleanly_in_lockstep(procs, rclpy_node, sig):
    from hsehv_msgs.msg import GuideForce

    from hsehv_ros.lockstep import LOCKSTEP_QOS

    forces = _counter(rclpy_node, GuideForce, 'guide/force', LOCKSTEP_QOS)
    sim = procs('hsehv_sim', 'simulator', '-p', 'active:=true')
    ctl = procs('hsehv_control', 'guide_controller')
    procs(
        'hsehv_sim',
        'rail_profile',
        *TRIP,
        '-p',
        'wait_for:=[shoe_excitation=1, guide/sensors=1]',
    )
    assert rclpy_node.spin_until(lambda: forces['n'] > 300, 120.0), (
        sim.output()[-2000:] + ctl.output()[-2000:]
    )
    _assert_clean(ctl, ctl.signal_twice(sig), f'guide_controller answering, {signal.Signals(sig).name} x2')
    assert sim.proc.poll() is None  # the simulator goes on, passive
    _assert_clean(sim, sim.signal_twice(sig), f'simulator in lockstep, {signal.Signals(sig).name} x2')


def test_analyser_stops_cleanly_during_intake(procs, rclpy_node):
    _, _, (analyser,), _ = _stream(procs, rclpy_node, analyser=True)
    _assert_clean(analyser, analyser.signal_twice(signal.SIGINT), 'analyser in intake, SIGINT x2')


def test_recorder_stops_cleanly_while_recording(procs, rclpy_node, tmp_path):
    _, _, (recorder,), _ = _stream(procs, rclpy_node, recorder_out=tmp_path / 'bag')
    _assert_clean(recorder, recorder.signal_twice(signal.SIGTERM), 'recorder recording, SIGTERM x2')
    assert (tmp_path / 'bag' / 'metadata.yaml').is_file()


def _optimiser(procs, rclpy_node):
    from hsehv_msgs.msg import OptimiseProgress
    from hsehv_msgs.srv import Optimise

    opt = procs('hsehv_opt', 'optimiser')
    client = rclpy_node.create_client(Optimise, '/optimiser/optimise')
    progress: list = []
    rclpy_node.create_subscription(OptimiseProgress, '/optimiser/progress', progress.append, 1000)
    assert rclpy_node.spin_until(client.service_is_ready, 30.0), opt.output()
    return opt, client, progress


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
def test_optimiser_stops_cleanly_during_an_optimisation(procs, rclpy_node, sig):
    from hsehv_msgs.srv import Optimise

    opt, client, progress = _optimiser(procs, rclpy_node)
    future = client.call_async(Optimise.Request(population=20, generations=1_000_000, seed=-1))
    assert rclpy_node.spin_until(lambda: any(p.phase == 'searching' for p in progress), 60.0), opt.output()
    _assert_clean(opt, opt.signal_twice(sig), f'optimiser searching, {signal.Signals(sig).name} x2')
    del future


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['int', 'term'])
def test_optimiser_stops_cleanly_after_an_optimisation(procs, rclpy_node, sig):
    from hsehv_msgs.srv import Optimise

    opt, client, progress = _optimiser(procs, rclpy_node)
    future = client.call_async(Optimise.Request(population=20, generations=20, seed=-1))
    assert rclpy_node.spin_until(future.done, 120.0), opt.output()
    assert future.result().success, future.result().message
    _assert_clean(opt, opt.signal_twice(sig), f'optimiser after a run, {signal.Signals(sig).name} x2')
