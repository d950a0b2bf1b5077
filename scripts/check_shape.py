"""Check the shape of the code in src/ (issue 17's "done when"); print each figure, exit 1 if a rule fails.

Rules, over the Python packages in ``src/<package>/<package>/`` (``setup.py``, ``launch/`` and
``test/`` shims are not library code and are left out):

1. **folders**: no folder holds more than 20 modules (``*.py`` files directly in it, ``__init__.py``
   not counted).
2. **long modules**: no module has more than 700 lines.
3. **circles**: the import graph of the project's modules has no circle. Every ``import`` of a project
   module counts, at module level and inside functions alike (``if TYPE_CHECKING:`` blocks are left
   out: they do not run). ``from a.b import c`` is an arrow to ``a.b.c`` when that is a module, else
   to ``a.b`` (its ``__init__``); relative imports are resolved. The implicit import of a parent
   package's ``__init__`` is not an arrow.
4. **function-level imports**: at most 10 imports of the project's own modules (any ``hsehv_*``
   package) inside a function or method of library code. Not library code, so not counted: modules
   in a ``nodes/`` folder (node entry points, which import late for start-up time), command-line
   modules (``__main__.py`` and ``cli.py``), and the body of any function named ``main`` (the
   command-line entry of a module).
5. **package.xml**: every third-party or project import of a package's code has its rosdep key in
   that package's ``package.xml`` (the check of ``tests/test_package_deps.py``, called from there).

Run: ``python scripts/check_shape.py [--src SRC]``.
"""

from __future__ import annotations

import argparse
import ast
import importlib.util
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MAX_MODULES_PER_FOLDER = 20
MAX_MODULE_LINES = 700
MAX_FUNCTION_LEVEL_IMPORTS = 10
PROJECT_PREFIX = 'hsehv_'
COMMAND_LINE_MODULES = ('__main__.py', 'cli.py')


@dataclass
class Shape:
    """The figures of a source tree."""

    folders: dict[str, int] = field(default_factory=dict)
    """Folder (relative to src) -> modules in it."""
    lines: dict[str, int] = field(default_factory=dict)
    """Module file (relative to src) -> lines."""
    arrows: dict[str, set[str]] = field(default_factory=dict)
    """Module name -> project modules it imports."""
    function_imports: list[str] = field(default_factory=list)
    """``file:line module`` of each counted function-level import of a project module."""


def library_files(src: Path) -> Iterator[tuple[str, Path]]:
    """(module name, file) of every module of the Python packages ``src/<package>/<package>/``."""
    for setup in sorted(src.glob('*/setup.py')):
        root = setup.parent / setup.parent.name
        for path in sorted(root.rglob('*.py')):
            parts = path.relative_to(setup.parent).with_suffix('').parts
            if parts[-1] == '__init__':
                parts = parts[:-1]
            yield '.'.join(parts), path


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == 'TYPE_CHECKING') or (
        isinstance(test, ast.Attribute) and test.attr == 'TYPE_CHECKING'
    )


def _imports(tree: ast.AST) -> Iterator[tuple[ast.Import | ast.ImportFrom, list[str]]]:
    """(import node, names of the enclosing functions) of every import that runs."""

    def walk(node: ast.AST, functions: list[str]) -> Iterator[tuple[ast.Import | ast.ImportFrom, list[str]]]:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for other in child.orelse:
                    yield from walk(ast.Module(body=[other], type_ignores=[]), functions)
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, functions
            inner = (
                [*functions, child.name]
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
                else functions
            )
            yield from walk(child, inner)

    yield from walk(tree, [])


def _targets(node: ast.Import | ast.ImportFrom, module: str, is_package: bool, known: set[str]) -> set[str]:
    """The project modules an import statement reaches."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
        return {_longest_known(n, known) for n in names if _longest_known(n, known)}
    if node.level:
        base = module.split('.') if is_package else module.split('.')[:-1]
        base = base[: len(base) - (node.level - 1)] if node.level > 1 else base
        target = '.'.join([*base, node.module] if node.module else base)
    else:
        target = node.module or ''
    out = set()
    for alias in node.names:
        full = f'{target}.{alias.name}'
        hit = full if full in known else _longest_known(target, known)
        if hit:
            out.add(hit)
    return out


def _longest_known(name: str, known: set[str]) -> str:
    parts = name.split('.')
    for n in range(len(parts), 0, -1):
        candidate = '.'.join(parts[:n])
        if candidate in known:
            return candidate
    return ''


def _counted(path: Path, functions: list[str]) -> bool:
    """A function-level import that rule 4 counts (library code, not a node or a command line)."""
    if not functions or 'main' in functions:
        return False
    return 'nodes' not in path.parts and path.name not in COMMAND_LINE_MODULES


def measure(src: Path) -> Shape:
    """The figures of the tree ``src``."""
    shape = Shape()
    files = list(library_files(src))
    known = {name for name, _ in files}
    for name, path in files:
        rel = str(path.relative_to(src))
        shape.lines[rel] = len(path.read_text(encoding='utf-8').splitlines())
        if path.name != '__init__.py':
            folder = str(path.parent.relative_to(src))
            shape.folders[folder] = shape.folders.get(folder, 0) + 1
        tree = ast.parse(path.read_text(encoding='utf-8'))
        arrows = shape.arrows.setdefault(name, set())
        for node, functions in _imports(tree):
            targets = _targets(node, name, path.name == '__init__.py', known) - {name}
            arrows |= targets
            if targets and _counted(path, functions):
                shape.function_imports.append(f'{rel}:{node.lineno} {", ".join(sorted(targets))}')
    return shape


def circles(arrows: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected parts of the import graph with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(arrows.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(sorted(part))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(arrows):
        if v not in index:
            visit(v)
    return sorted(out)


def undeclared(src: Path) -> dict[str, list[str]]:
    """Package -> imports its package.xml does not declare (the logic of tests/test_package_deps.py)."""
    spec = importlib.util.spec_from_file_location('_package_deps', REPO / 'tests' / 'test_package_deps.py')
    assert spec is not None and spec.loader is not None
    deps = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(deps)
    deps.SRC = src
    out = {}
    for setup in sorted(src.glob('*/setup.py')):
        package = setup.parent.name
        declared = deps._declared(package)  # the test module's own helpers, reused
        missing = [
            f'{deps.ROSDEP_KEY.get(n, n)} ({w})'
            for n, w in sorted(deps._imports(package).items())
            if deps.ROSDEP_KEY.get(n, n) not in declared
        ]
        if missing:
            out[package] = missing
    return out


def report(src: Path) -> tuple[list[str], bool]:
    """The lines to print and whether every rule holds."""
    shape = measure(src)
    big_folders = {f: n for f, n in shape.folders.items() if n > MAX_MODULES_PER_FOLDER}
    long_modules = {f: n for f, n in shape.lines.items() if n > MAX_MODULE_LINES}
    found = circles(shape.arrows)
    missing = undeclared(src)
    largest = max(shape.folders.items(), key=lambda x: x[1], default=('-', 0))
    longest = max(shape.lines.items(), key=lambda x: x[1], default=('-', 0))
    lines = [
        f'modules: {len(shape.lines)}; import arrows between project modules: '
        f'{sum(len(v) for v in shape.arrows.values())}',
        f'folders over {MAX_MODULES_PER_FOLDER} modules: {len(big_folders)} '
        f'(largest: {largest[0]}, {largest[1]})',
        *(f'  {f}: {n} modules' for f, n in sorted(big_folders.items())),
        f'modules over {MAX_MODULE_LINES} lines: {len(long_modules)} (longest: {longest[0]}, {longest[1]})',
        *(f'  {f}: {n} lines' for f, n in sorted(long_modules.items(), key=lambda x: -x[1])),
        f'import circles: {len(found)}',
        *(f'  {" <-> ".join(c)}' for c in found),
        f'function-level imports of own modules in library code: {len(shape.function_imports)} '
        f'(at most {MAX_FUNCTION_LEVEL_IMPORTS})',
        *(f'  {s}' for s in shape.function_imports),
        f'packages whose package.xml misses an import: {len(missing)}',
        *(f'  {p}: {", ".join(m)}' for p, m in sorted(missing.items())),
    ]
    ok = (
        not big_folders
        and not long_modules
        and not found
        and len(shape.function_imports) <= MAX_FUNCTION_LEVEL_IMPORTS
        and not missing
    )
    lines.append('shape: ok' if ok else 'shape: FAILED')
    return lines, ok


def main(argv: list[str] | None = None) -> int:
    """Print the figures; 0 if every rule holds, else 1."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--src', type=Path, default=REPO / 'src', help='source tree (default: src/)')
    args = p.parse_args(argv)
    lines, ok = report(args.src)
    print('\n'.join(lines))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
