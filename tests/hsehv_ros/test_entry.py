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
        self.pub.publish(__import__('std_msgs.msg').msg.Float64(data=time.time()))

    def close(self):
        time.sleep(0.3)  # a bounded close (a recorder draining) that a second signal must not cut
        print('closed', flush=True)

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
