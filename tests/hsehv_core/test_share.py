"""One lookup of share files: the optimiser's command line and node, the limits and the study read the
copy that belongs to the code that runs (source tree from source, the install's share when installed)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hsehv_analysis.iso.limits import default_limits_file
from hsehv_bringup.graph import config_file
from hsehv_core.share import package_file
from hsehv_opt.config import default_config_path
from hsehv_ros.paths import share_file

REPO = Path(__file__).resolve().parents[2]
LOOKUPS = r"""
from hsehv_analysis.iso.limits import default_limits_file
from hsehv_opt.config import default_config_path
from hsehv_ros.paths import share_file
print(default_config_path())
print(share_file('hsehv_opt', 'config/optimiser.yaml'))
print(default_limits_file())
"""


def test_from_source_every_lookup_reads_the_source_tree():
    opt = REPO / 'src' / 'hsehv_opt' / 'config' / 'optimiser.yaml'
    assert default_config_path() == opt
    assert share_file('hsehv_opt', 'config/optimiser.yaml') == opt  # what the node reads
    assert config_file('hsehv_opt', 'optimiser.yaml') == opt
    assert default_limits_file() == REPO / 'src' / 'hsehv_analysis' / 'config' / 'limits.yaml'


def test_an_unknown_package_is_one_clear_error():
    with pytest.raises(FileNotFoundError, match='no_such_pkg'):
        package_file('no_such_pkg', 'config/x.yaml')


@pytest.mark.slow
def test_installed_every_lookup_reads_the_installed_share():
    install = REPO / 'install'
    if not (install / 'hsehv_opt' / 'share' / 'hsehv_opt' / 'config' / 'optimiser.yaml').is_file():
        pytest.skip('workspace not built (make setup)')
    site = sorted(install.glob('*/lib/python3*/site-packages'))
    env = {'PATH': '/usr/bin:/bin', 'PYTHONPATH': os.pathsep.join(map(str, site))}
    out = subprocess.run(
        [sys.executable, '-c', LOOKUPS],
        capture_output=True,
        text=True,
        env=env,
        cwd='/',
        timeout=300,
        check=False,
    )
    assert out.returncode == 0, out.stderr
    opt, node, limits = (Path(line) for line in out.stdout.split())
    assert opt == node == install / 'hsehv_opt' / 'share' / 'hsehv_opt' / 'config' / 'optimiser.yaml'
    assert limits == install / 'hsehv_analysis' / 'share' / 'hsehv_analysis' / 'config' / 'limits.yaml'
