"""`colcon test` entry: tests/hsehv_control without the ros-marked tests (those run in make test's netns)."""

import subprocess
import sys
from pathlib import Path


def test_library():
    cmd = [sys.executable, '-m', 'pytest', '-q', '-m', 'not ros', 'tests/hsehv_control']
    done = subprocess.run(cmd, cwd=Path(__file__).resolve().parents[3], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-6000:] + done.stderr[-2000:]
