"""Every package.xml declares what its package's code imports: each third-party or project import of a
module (found by walking its AST, function-level imports included) has a rosdep key in the package's
``depend``/``exec_depend`` list."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'
ROSDEP_KEY = {
    'numpy': 'python3-numpy',
    'scipy': 'python3-scipy',
    'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'rosbags': 'python3-rosbags-pip',
    'pymoo': 'python3-pymoo-pip',
    'dask': 'python3-dask',
    'distributed': 'python3-distributed',
    'pyarrow': 'python3-pyarrow',
    'mcap': 'python3-mcap-pip',
}
"""Python import name -> rosdep key, for imports that are not ROS packages of the same name."""
PYTHON_PACKAGES = sorted(p.parent.name for p in SRC.glob('*/setup.py'))


def _imports(package: str) -> dict[str, str]:
    """Top-level name -> a module that imports it (absolute imports only, the package itself left out)."""
    root = SRC / package
    files = [*sorted((root / package).rglob('*.py')), *sorted((root / 'launch').glob('*.py'))]
    out: dict[str, str] = {}
    for path in files:
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top != package and top not in sys.stdlib_module_names:
                    out.setdefault(top, str(path.relative_to(SRC)))
    return out


def _declared(package: str) -> set[str]:
    tree = ET.parse(SRC / package / 'package.xml')
    return {e.text.strip() for tag in ('depend', 'exec_depend') for e in tree.getroot().iter(tag) if e.text}


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_every_import_is_declared(package):
    declared = _declared(package)
    missing = {
        name: where for name, where in _imports(package).items() if ROSDEP_KEY.get(name, name) not in declared
    }
    assert not missing, f'{package}/package.xml does not declare ' + ', '.join(
        f'{ROSDEP_KEY.get(n, n)} (imported by {w})' for n, w in sorted(missing.items())
    )


def test_the_simulator_does_not_know_the_analyser():
    assert 'hsehv_analysis' not in _imports('hsehv_sim')
