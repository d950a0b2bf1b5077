"""Each row of docs/development.md's "One home per concept" table has one definition in src/: a
second copy (a definition by the same name, the literal, or the idiom the home replaces) fails here."""

from __future__ import annotations

import ast
import os
import re
from pathlib import Path

import pytest

SRC = Path(os.environ.get('HSEHV_ONE_HOME_SRC', Path(__file__).resolve().parents[1] / 'src'))
TABLE = Path(__file__).resolve().parents[1] / 'docs' / 'development.md'


def _modules() -> dict[str, str]:
    out = {}
    for path in sorted(SRC.rglob('*.py')):
        rel = path.relative_to(SRC).as_posix()
        if '/test/' in rel or rel.split('/')[-1] == 'setup.py':
            continue
        out[rel] = path.read_text(encoding='utf-8')
    return out


MODULES = _modules()
TREES = {rel: ast.parse(text) for rel, text in MODULES.items()}


def _defined(name: str) -> set[str]:
    """Modules that define a function or class ``name`` (at any level)."""
    return {
        rel
        for rel, tree in TREES.items()
        for node in ast.walk(tree)
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name == name
    }


def _code_matches(pattern: str) -> set[str]:
    """Modules whose code (comments and docstrings left out) matches ``pattern``."""
    found = set()
    for rel, tree in TREES.items():
        for node in ast.walk(tree):
            if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
                continue  # a docstring
            if isinstance(
                node, (ast.Call, ast.Assign, ast.AnnAssign, ast.Return, ast.JoinedStr, ast.BinOp, ast.Raise)
            ):
                if re.search(pattern, ast.unparse(node)):
                    found.add(rel)
                    break
    return found


def _float_constants(values: tuple[float, ...]) -> set[str]:
    return {
        rel
        for rel, tree in TREES.items()
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, float) and node.value in values
    }


def _parser_classes() -> set[str]:
    return {
        rel
        for rel, tree in TREES.items()
        for node in ast.walk(tree)
        if isinstance(node, ast.ClassDef)
        and any(ast.unparse(b).endswith('ArgumentParser') for b in node.bases)
    }


CORE = 'hsehv_core/hsehv_core/'
IDENTIFY = 'hsehv_opt/hsehv_opt/identify/'
ROWS: list[tuple[str, str, set[str], set[str]]] = [
    # (row of the table, what is looked for, where it is found, where it may be)
    (
        "the paper's KLK2 car",
        'KLK2 =',
        {r for r in MODULES if re.search(r'^KLK2\w* = ', MODULES[r], re.M)},
        {'hsehv_sim/hsehv_sim/car.py'},
    ),
    (
        'numbers printed in the paper',
        'TABLE1 =',
        {r for r in MODULES if re.search(r'^TABLE[124]\w* = ', MODULES[r], re.M)},
        {'hsehv_sim/hsehv_sim/paper.py'},
    ),
    (
        'eq 17',
        'def coupled_frequencies',
        _defined('coupled_frequencies'),
        {'hsehv_sim/hsehv_sim/frequencies.py'},
    ),
    ('the sine case', 'def sine_response', _defined('sine_response'), {'hsehv_sim/hsehv_sim/sine.py'}),
    ('state-space matrices', 'class CarSystem', _defined('CarSystem'), {'hsehv_sim/hsehv_sim/statespace.py'}),
    (
        'the excitation of a trip',
        'def trip_excitation',
        _defined('trip_excitation'),
        {'hsehv_sim/hsehv_sim/trip.py'},
    ),
    ('max-min peak-to-peak', 'def max_min', _defined('max_min'), {'hsehv_sim/hsehv_sim/peaks.py'}),
    (
        'JSON-ready numbers',
        'def jsonable',
        _defined('jsonable') | _defined('_jsonable_number'),
        {CORE + 'jsonable.py'},
    ),
    ('1 mg in m/s^2', '9.80665 or 9.80665e-3', _float_constants((9.80665, 9.80665e-3)), {CORE + 'units.py'}),
    (
        'non-dominated filter',
        'def nondominated_2d',
        _defined('nondominated_2d'),
        {CORE + 'pareto.py'},
    ),
    (
        'the min-max choice of one design',
        'def comprehensive_values or def select',
        _defined('comprehensive_values') | _defined('minmax_normalise') | _defined('select'),
        {CORE + 'pareto.py'},
    ),
    ('archive merge', 'def merge_archive', _defined('merge_archive'), {'hsehv_opt/hsehv_opt/algorithms.py'}),
    (
        'Table 2 as data',
        'def load_table2',
        _defined('load_table2'),
        {'hsehv_opt/hsehv_opt/studies/table2.py'},
    ),
    (
        'a node process',
        'class NodeProcess',
        _defined('NodeProcess'),
        {'hsehv_bringup/hsehv_bringup/graph.py'},
    ),
    (
        'node entry',
        'rclpy.init(args=',
        _code_matches(r'rclpy\.init\(args='),
        {'hsehv_ros/hsehv_ros/entry.py'},
    ),
    (
        'the schema names of the JSON documents',
        "'hsehv.<document>/<version>' literal",
        _code_matches(r"'hsehv\.\w+/\d+'"),
        {CORE + 'schema.py'},
    ),
    (
        'the car with active guides',
        'class ActiveRide',
        _defined('ActiveRide'),
        {'hsehv_sim/hsehv_sim/active/plant.py'},
    ),
    (
        'actuator and active-guide sensor models',
        'class ActuatorModel / GuideSensorModel / SensorReading',
        _defined('ActuatorModel') | _defined('GuideSensorModel') | _defined('SensorReading'),
        {'hsehv_sim/hsehv_sim/active/actuator.py', 'hsehv_sim/hsehv_sim/active/sensors.py'},
    ),
    (
        'guide controllers, the rail map',
        'def make_controller / class RailMap',
        _defined('make_controller') | _defined('RailMap'),
        {'hsehv_control/hsehv_control/controllers.py', 'hsehv_control/hsehv_control/railmap.py'},
    ),
    (
        "a controller's ride figures",
        'def evaluate (hsehv_control)',
        {r for r in _defined('evaluate') if r.startswith('hsehv_control/')},
        {'hsehv_control/hsehv_control/evaluate.py'},
    ),
    (
        'fixed-offset decoding of Imu, AccelStamped and CarState blocks',
        'def decode_at / decode_carstate_blocks / _carstate_layout',
        _defined('decode_at') | _defined('decode_carstate_blocks') | _defined('_carstate_layout'),
        {'hsehv_analysis/hsehv_analysis/recordings/cdr.py'},
    ),
    (
        'rosbag2 messages in bulk',
        'def bulk_blocks',
        _defined('bulk_blocks'),
        {'hsehv_analysis/hsehv_analysis/recordings/bulkread.py'},
    ),
    (
        "an sqlite3 file's messages from its B-tree pages",
        'def open_pages / varints / class PageFile',
        _defined('open_pages') | _defined('varints') | _defined('PageFile'),
        {'hsehv_analysis/hsehv_analysis/recordings/sqlite_pages.py'},
    ),
    (
        'opening a rosbag2 bag',
        'class BagReader / FolderSqlite3',
        _defined('BagReader') | _defined('FolderSqlite3'),
        {'hsehv_analysis/hsehv_analysis/recordings/bulkread.py'},
    ),
    (
        'the warm bag-analysis process',
        'class BagWorker',
        _defined('BagWorker'),
        {'hsehv_analysis/hsehv_analysis/recordings/bagjob.py'},
    ),
    ('stamps', 'def from_ns', _defined('from_ns'), {'hsehv_ros/hsehv_ros/stamps.py'}),
    (
        'QoS',
        'depth=10000',
        {r for r in MODULES if 'depth=10000' in MODULES[r] or 'STREAM_DEPTH =' in MODULES[r]},
        {'hsehv_ros/hsehv_ros/qos.py'},
    ),
    (
        'request paths',
        'def check_readable',
        _defined('check_readable') | _defined('check_writable'),
        {'hsehv_ros/hsehv_ros/paths.py'},
    ),
    ('exit-2 parser', 'class ...(ArgumentParser)', _parser_classes(), {CORE + 'cliargs.py'}),
    (
        'finite argument',
        'raise ArgumentTypeError',
        _code_matches(r'ArgumentTypeError\('),
        {CORE + 'cliargs.py'},
    ),
    ('path checks', 'S_ISFIFO', _code_matches(r'S_ISFIFO'), {CORE + 'paths.py'}),
    ('write probe', 'mkstemp(', _code_matches(r'mkstemp\('), {CORE + 'paths.py'}),
    (
        'one-line error',
        "' '.join(str(exc).split())",
        _code_matches(r"""['"] ['"]\.join\(str\(\w+\)\.split\(\)\)"""),
        {CORE + 'text.py'},
    ),
    (
        'table I/O',
        'pq.write_table / write_csv',
        _code_matches(r'\b(pq|parquet)\.write_table\(|pacsv\.write_csv\('),
        {CORE + 'tables.py'},
    ),
    (
        'node ranges of the car',
        '1.0e9 / 1.0e7 / 1.0e6 / 1.0e5 range literals',
        _code_matches(
            r'\bhigh=(1000000\.0|10000000\.0|1000000000\.0)\b'
            r'|\((0\.0|1\.0), (100000\.0|10000000\.0|1000000000\.0)\)'
        ),
        {'hsehv_sim/hsehv_sim/car.py'},
    ),
    (
        "the optimiser's request fields",
        "a list of the request's field names",
        _code_matches(r"'lower_shoe_distance', 'speed'"),
        {'hsehv_opt/hsehv_opt/config.py'},
    ),
    ('Dask client', 'LocalCluster(', _code_matches(r'\bLocalCluster\('), {CORE + 'cluster.py'}),
    (
        'output-only modes',
        'def estimate_modes / def output_only_modes',
        _defined('estimate_modes') | _defined('output_only_modes'),
        {'hsehv_analysis/hsehv_analysis/diagnosis/modal.py', 'hsehv_opt/hsehv_opt/identify/model.py'},
    ),
    (
        'Welch PSD of the constant-speed part',
        'signal.welch(',
        _code_matches(r'\bwelch\('),
        {r for r in MODULES if r.startswith(('hsehv_analysis/hsehv_analysis/diagnosis/', IDENTIFY))},
    ),
]


@pytest.mark.parametrize(('row', 'what', 'found', 'home'), ROWS, ids=[r[0] for r in ROWS])
def test_one_definition(row, what, found, home):
    assert found, f'{row}: {what} not found at all (the guard no longer looks at the right thing)'
    assert found <= home, f'{row}: {what} outside its home {sorted(home)}: {sorted(found - home)}'


def test_every_row_of_the_table_is_guarded():
    text = TABLE.read_text(encoding='utf-8')
    table = text[text.index('## One home per concept') :]
    rows = [line for line in table.splitlines()[4:] if line.startswith('| ')]
    guarded = [r[0] for r in ROWS]
    for line in rows:
        concept = line.split('|')[1].strip()
        assert any(g.lower() in concept.lower() for g in guarded), f'row without a guard: {concept}'
