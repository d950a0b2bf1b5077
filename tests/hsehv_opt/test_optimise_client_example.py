"""docs/examples/optimise_client.py, the README's service call without the ros2 CLI, against the real
optimiser node over DDS."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

EXAMPLE = Path(__file__).resolve().parents[2] / 'docs' / 'examples' / 'optimise_client.py'


def _run(env, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(EXAMPLE), *args], env=env, capture_output=True, text=True, timeout=180
    )


def _answered(env, *args: str) -> subprocess.CompletedProcess:
    """The example's run, once more if its answer was lost (the discovery race of docs/ros-tools.md)."""
    r = _run(env, *args, '--timeout', '60')
    if r.returncode == 2 and 'no answer' in r.stderr:
        r = _run(env, *args, '--timeout', '60')
    return r


def test_the_example_client_gets_a_design_and_says_a_refusal(start_node, ros_env_for):
    proc = start_node('hsehv_opt', 'optimiser')
    r = _answered(ros_env_for, '--population', '20', '--generations', '30', '--seed', '1')
    assert r.returncode == 0, r.stderr + proc.output()[-2000:]
    chosen = r.stdout.splitlines()[0]
    assert chosen.startswith('chosen: k ') and ' N/m, c ' in chosen and '(true model)' in chosen, r.stdout
    # a request the node refuses: exit 1 and its message, the node still serving
    r = _answered(ros_env_for, '--population', '3')
    assert r.returncode == 1 and 'optimise failed:' in r.stderr and 'population' in r.stderr, r.stderr
    assert proc.proc.poll() is None
