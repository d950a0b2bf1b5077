"""scripts/check_shape.py: the shape rules of issue 17 (folders, long modules, circles, imports, deps)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / 'scripts' / 'check_shape.py'
_spec = importlib.util.spec_from_file_location('check_shape', SCRIPT)
assert _spec is not None and _spec.loader is not None
check_shape = importlib.util.module_from_spec(_spec)
sys.modules['check_shape'] = check_shape
_spec.loader.exec_module(check_shape)

PACKAGE_XML = '<?xml version="1.0"?>\n<package format="3"><name>{0}</name></package>\n'


def _tree(src: Path, files: dict[str, str]) -> Path:
    """A source tree with one package ``hsehv_x`` holding ``files`` (path in the package -> text)."""
    root = src / 'hsehv_x'
    (root / 'hsehv_x').mkdir(parents=True)
    (root / 'setup.py').write_text('')
    (root / 'package.xml').write_text(PACKAGE_XML.format('hsehv_x'))
    (root / 'hsehv_x' / '__init__.py').write_text('')
    for name, text in files.items():
        path = root / 'hsehv_x' / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return src


def test_a_clean_tree_passes_and_prints_each_figure(tmp_path: Path) -> None:
    src = _tree(tmp_path, {'a.py': 'import os\n', 'b.py': 'from hsehv_x import a\n'})
    lines, ok = check_shape.report(src)
    assert ok, lines
    text = '\n'.join(lines)
    for figure in (
        'folders over 20',
        'modules over 700',
        'import circles: 0',
        'function-level',
        'package.xml',
    ):
        assert figure in text


def test_a_folder_of_21_modules_fails(tmp_path: Path) -> None:
    src = _tree(tmp_path, {f'm{i}.py': '' for i in range(21)})
    lines, ok = check_shape.report(src)
    assert not ok and 'folders over 20 modules: 1' in '\n'.join(lines)
    src20 = _tree(tmp_path / 'b', {f'm{i}.py': '' for i in range(20)})
    assert check_shape.report(src20)[1]


def test_a_module_over_700_lines_fails(tmp_path: Path) -> None:
    src = _tree(tmp_path, {'long.py': 'x = 1\n' * 701, 'ok.py': 'x = 1\n' * 700})
    lines, ok = check_shape.report(src)
    assert not ok
    assert check_shape.measure(src).lines['hsehv_x/hsehv_x/long.py'] == 701
    assert 'modules over 700 lines: 1' in '\n'.join(lines)


def test_a_circle_hidden_by_a_function_level_import_is_found(tmp_path: Path) -> None:
    src = _tree(
        tmp_path,
        {
            'a.py': 'from hsehv_x.b import g\n\ndef f():\n    return g()\n',
            'b.py': 'def g():\n    from hsehv_x import a  # late: hides the circle\n    return a\n',
            'sub/__init__.py': '',
            'sub/c.py': 'from .. import b\nfrom . import d\n',
            'sub/d.py': 'from ..sub import c\n',
        },
    )
    found = check_shape.circles(check_shape.measure(src).arrows)
    assert ['hsehv_x.a', 'hsehv_x.b'] in found
    assert ['hsehv_x.sub.c', 'hsehv_x.sub.d'] in found  # relative imports resolved
    assert not check_shape.report(src)[1]


def test_type_checking_imports_are_no_arrows(tmp_path: Path) -> None:
    src = _tree(
        tmp_path,
        {
            'a.py': 'from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from hsehv_x import b\n',
            'b.py': 'from hsehv_x import a\n',
        },
    )
    assert check_shape.circles(check_shape.measure(src).arrows) == []


def test_function_level_imports_counted_in_library_code_only(tmp_path: Path) -> None:
    late = 'def f():\n    from hsehv_x import a\n    return a\n'
    src = _tree(
        tmp_path,
        {
            'a.py': '',
            'lib.py': late,
            'nodes/__init__.py': '',
            'nodes/node.py': late,
            '__main__.py': late,
            'cli.py': late,
            'tool.py': 'def main():\n    from hsehv_x import a\n    return a\n',
            'lib2.py': 'import os\n\ndef f():\n    import json\n    return json, os\n',
        },
    )
    assert check_shape.measure(src).function_imports == ['hsehv_x/hsehv_x/lib.py:2 hsehv_x.a']
    many = _tree(tmp_path / 'many', {'a.py': '', **{f'l{i}.py': late for i in range(11)}})
    lines, ok = check_shape.report(many)
    assert not ok and 'function-level imports of own modules in library code: 11' in '\n'.join(lines)


def test_an_undeclared_import_fails(tmp_path: Path) -> None:
    src = _tree(tmp_path, {'a.py': 'import numpy\n'})
    lines, ok = check_shape.report(src)
    assert not ok
    assert 'hsehv_x: python3-numpy' in '\n'.join(lines)


def test_src_keeps_its_shape() -> None:
    """The rules hold on src/ (about a second: in ``make check``, so that a module grown past the
    limit is seen before the full suite)."""
    out = subprocess.run([sys.executable, str(SCRIPT)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'shape: ok' in out.stdout
