"""Helpers shared by test modules (tests/ is on pytest's pythonpath): the command lines run as
processes (modules, and nodes that must refuse to start), and FIFOs that tell whether anything
opened them."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

PACKAGES_OF = {
    'hsehv_analysis': ('hsehv_core', 'hsehv_analysis'),
    'hsehv_sim': ('hsehv_core', 'hsehv_sim'),
    'hsehv_opt': ('hsehv_core', 'hsehv_opt', 'hsehv_sim', 'hsehv_analysis'),
    'hsehv_control': ('hsehv_core', 'hsehv_control', 'hsehv_sim', 'hsehv_analysis'),
}
"""The source packages a command's process sees: its own and what it depends on, nothing more (so a
test also fails when a module imports a package it must not need)."""


def run_module(
    module: str, *args: str, timeout: float = 900, inherit_env: bool = False
) -> subprocess.CompletedProcess[str]:
    """``python -m module args`` from the repository with the sources of ``PACKAGES_OF[module]`` and
    plots on Agg. ``inherit_env``: start from this process's environment (else only PATH)."""
    env = dict(os.environ) if inherit_env else {'PATH': '/usr/bin:/bin'}
    env['PYTHONPATH'] = os.pathsep.join(str(REPO / 'src' / p) for p in PACKAGES_OF[module])
    env['MPLBACKEND'] = 'Agg'
    return subprocess.run(
        [sys.executable, '-m', module, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=timeout,
        check=False,
    )


@contextlib.contextmanager
def watched_fifo(path: Path) -> Iterator[threading.Event]:
    """Make a FIFO at path; the event yielded is set if a reader opens it. A writer thread waits for
    a reader (so a reader that wrongly opens it does not hang the test) and is released on exit."""
    os.mkfifo(path)
    opened = threading.Event()

    def writer() -> None:
        try:
            fd = os.open(path, os.O_WRONLY)
            opened.set()
            os.close(fd)
        except OSError:
            pass

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    try:
        yield opened
    finally:
        os.close(os.open(path, os.O_RDONLY | os.O_NONBLOCK))  # lets a waiting writer go
        thread.join(timeout=10)


def ros_args(*params: str) -> list[str]:
    """``--ros-args -p NAME:=VALUE ...`` for the parameters ``params`` (``NAME:=VALUE`` each)."""
    out = ['--ros-args']
    for p in params:
        out += ['-p', p]
    return out


def run_to_exit(executable, env: dict[str, str], package: str, exe: str, *params: str, timeout: float = 30.0):
    """Run a node that must refuse to start; (returncode, output). A node that keeps running fails.

    ``executable``: the ``executable`` fixture (package, name -> path); ``env``: the ROS environment.
    """
    proc = subprocess.Popen(
        [str(executable(package, exe)), *ros_args(*params)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f'{exe} {params} did not refuse to start:\n{out[-2000:]}')
    return proc.returncode, out


class RefusingPublisher:
    """Stands in for an rclpy publisher that refuses ``times`` publishes, as a writer whose history is
    full of unacknowledged messages does (``RCLError`` "cannot publish data"), of the first message
    for which ``at(msg)`` holds, then takes it. A message taken goes to ``record(msg)`` and, unless
    ``forward`` is false, to the real publisher; everything else is the real publisher's."""

    def __init__(self, real, *, at, times: int, record=None, forward: bool = True) -> None:
        self.real, self.at, self.left, self.record, self.forward = real, at, times, record, forward

    def __getattr__(self, name: str):
        return getattr(self.real, name)

    def publish(self, msg) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

        if self.left and self.at(msg):
            self.left -= 1
            raise _rclpy.RCLError('Failed to publish: cannot publish data')
        if self.record is not None:
            self.record(msg)
        if self.forward:
            self.real.publish(msg)
