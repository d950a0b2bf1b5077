"""hsehv_ros.entry.run in a real process: exit codes, one-line start-up errors, signals once or twice."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

NODE = r"""
import sys, time
START = time.monotonic()
from rclpy.node import Node
from hsehv_ros.entry import run
from hsehv_ros.parameters import ParameterError

class Busy(Node):
    def __init__(self):
        super().__init__('busy')
        if '--bad' in sys.argv:
            raise ParameterError('parameter rate: 0.0 is outside [1, 10]')
        self.pub = self.create_publisher(__import__('std_msgs.msg').msg.Float64, 'x', 10)
        self.sub = self.create_subscription(__import__('std_msgs.msg').msg.Float64, 'x', lambda m: None, 10)
        self.create_timer(0.0005, self.tick)
        if '--slow-build' in sys.argv:  # a constructor that ends with something slow (a design)
            print('building', flush=True)
            time.sleep(1.5)
        print('ready', flush=True)

    def tick(self):
        if '--crash' in sys.argv and time.monotonic() - START > 0.5:
            raise ValueError('a genuine error in a callback')
        self.pub.publish(__import__('std_msgs.msg').msg.Float64(data=time.time()))

    def destroy_node(self):
        if '--stuck-teardown' in sys.argv:  # as a DDS participant destruction that never returns
            time.sleep(60.0)
        if '--stuck-teardown-holding-the-gil' in sys.argv:  # as above, in C code that keeps the GIL
            __import__('ctypes').PyDLL(None).sleep(60)
        if '--slow-teardown' in sys.argv:  # longer than the bound
            time.sleep(3.0)
        super().destroy_node()

    def close(self):
        time.sleep(0.3)  # a bounded close (a recorder draining) that a second signal must not cut
        print('closed', flush=True)

if '--stuck-context-holding-the-gil' in sys.argv:  # the context's destruction, after the node's
    import gc, rclpy.context

    def stuck(self):
        gc.collect()
        junk = [bytes(200) for _ in range(10000)]  # reuse what was freed
        __import__('ctypes').PyDLL(None).sleep(60)

    rclpy.context.Context.destroy = stuck

sys.exit(run(Busy, name='busy'))
"""


def start(*args):
    return subprocess.Popen(
        [sys.executable, '-c', NODE, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def wait_ready(proc, timeout=20.0):
    deadline = time.monotonic() + timeout
    line = proc.stdout.readline()
    assert line.strip() == 'ready' or time.monotonic() > deadline, line


def stop_stuck(flag: str) -> tuple[int, str, str, float]:
    """Start the node with ``flag``, Ctrl-C it once ready: (exit code, stdout, stderr, seconds to end)."""
    proc = start(flag)
    wait_ready(proc)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    out, err = proc.communicate(timeout=30)
    return proc.returncode, out, err, time.monotonic() - t0


def test_startup_error_is_one_line_exit_2():
    proc = start('--bad')
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert err.strip() == 'busy: parameter rate: 0.0 is outside [1, 10]'


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize('times', [1, 2])
def test_signal_to_process_group_exits_0_without_traceback(sig, times):
    proc = start()
    wait_ready(proc)
    time.sleep(0.5)  # let the timer and the subscription run: the signal lands during intake
    for _ in range(times):
        os.killpg(proc.pid, sig)
        time.sleep(0.05)
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err, err
    assert 'closed' in out


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_while_the_node_is_built_still_closes_it(sig):
    """A Ctrl-C in the node's constructor used to raise there: the half-built node was never closed
    (an optimiser's worker process outlived it, a recorder's bag stayed open)."""
    proc = start('--slow-build')
    assert proc.stdout.readline().strip() == 'building'
    os.killpg(proc.pid, sig)
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err, err
    assert 'closed' in out, (out, err)


def test_a_teardown_that_never_returns_is_bounded_after_close():
    """Fast DDS can deadlock while a participant is destroyed (hsehv_ros.entry.TEARDOWN_LIMIT): once
    the node has closed, the process ends with its exit code and one line, not never."""
    code, out, err, took = stop_stuck('--stuck-teardown')
    assert code == 0, err
    assert 'closed' in out and 'DDS teardown not finished 1 s after the node closed' in err, err
    assert 'Traceback' not in err, err
    assert took < 10.0, took  # a bound, not the 60 s of the stuck call


def test_a_teardown_stuck_holding_the_interpreter_lock_still_ends_with_0():
    """The same deadlock inside a call that keeps the GIL (rclpy's destroy_node into rmw, seen 1 in
    30 graph stops): no Python thread can run, so the watchdog is a POSIX timer whose thread calls
    _exit(0) (was: faulthandler's fallback, exit code 1 and the stacks, a stop counted unclean)."""
    code, out, err, took = stop_stuck('--stuck-teardown-holding-the-gil')
    assert code == 0, err
    assert 'closed' in out, out
    assert (
        err.strip()
        .splitlines()[-1]
        .startswith(
            'busy: DDS teardown blocked with the interpreter lock held 1.25 s after the node closed; ending '
            'the process, nothing of the node is lost; exit status: '  # then strerror(0): "Success"
        )
    ), err
    assert 'Traceback' not in err and 'most recent call first' not in err, err
    assert took < 10.0, took


def test_a_context_destruction_stuck_holding_the_interpreter_lock_is_bounded_too():
    """The teardown goes on after the node (the context, with the DDS participant): the same bound
    holds there, and its line is whole (the C library reads it from a buffer that must still live)."""
    code, _, err, _ = stop_stuck('--stuck-context-holding-the-gil')
    assert code == 0, err
    assert (
        err.strip().splitlines()[-1].startswith('busy: DDS teardown blocked with the interpreter lock held')
    ), err


def test_a_genuine_error_keeps_its_exit_code():
    """The teardown bound is for stops only: an error while spinning still ends with its traceback and
    a non-zero exit code, however long the process then takes to end."""
    proc = start('--crash', '--slow-teardown')
    out, err = proc.communicate(timeout=60)
    assert proc.returncode not in (0, None), (proc.returncode, err)
    assert 'ValueError: a genuine error in a callback' in err, err
