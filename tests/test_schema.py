"""Every JSON output names its schema and validates against docs/schema/<name>.schema.json.

The documents are real output of the command lines on real inputs (the EVA export, a bag, the
OTIS rides diagnosed, the optimiser and simulator); the schemas are strict enough that a renamed
or missing key fails (required keys, no additional properties).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from helpers import run_module

jsonschema = pytest.importorskip('jsonschema')
from referencing import Registry, Resource  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SCHEMAS = REPO / 'docs' / 'schema'
EVA = REPO / '..' / 'shared' / 'data' / 'eva' / '2024F1447R01.txt'
OTIS = (REPO / '..' / 'shared' / 'data' / 'realdata' / 'elevator' / 'otis_lift_check').resolve()


def _registry() -> Registry:
    return Registry().with_resources(
        (p.name, Resource.from_contents(json.loads(p.read_text()))) for p in SCHEMAS.glob('*.schema.json')
    )


def errors(doc: dict) -> list[str]:
    """Schema violations of doc, by the schema its ``schema`` key names."""
    name = str(doc.get('schema', 'hsehv.missing/0')).split('/')[0]
    path = SCHEMAS / f'{name}.schema.json'
    assert path.is_file(), f'no schema file for {doc.get("schema")!r}'
    schema = json.loads(path.read_text())
    validator = jsonschema.Draft202012Validator(schema, registry=_registry())
    return [f'{list(e.absolute_path)}: {e.message[:200]}' for e in validator.iter_errors(doc)]


def valid(doc: dict) -> dict:
    assert not errors(doc), errors(doc)[:5]
    return doc


def cli_json(module: str, *args: str) -> dict:
    out = run_module(module, *args)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout)


def test_schema_files_are_schemas_and_every_name_has_one() -> None:
    from hsehv_core import schema

    names = {v for k, v in vars(schema).items() if k.isupper()}
    for name in names:
        path = SCHEMAS / f'{name.split("/")[0]}.schema.json'
        doc = json.loads(path.read_text())
        jsonschema.Draft202012Validator.check_schema(doc)
        assert doc['properties']['schema'] == {
            'const': name,
            'description': doc['properties']['schema']['description'],
        }


@pytest.fixture(scope='module')
def eva_doc() -> dict:
    if not EVA.is_file():
        pytest.skip(f'EVA export absent: {EVA}')
    return cli_json('hsehv_analysis', str(EVA), '--json', '--diagnose')


@pytest.mark.slow
def test_ride_json_of_the_eva_export(eva_doc: dict) -> None:
    doc = valid(eva_doc)
    assert doc['schema'] == 'hsehv.ride/1' and doc['diagnostics']['schema'] == 'hsehv.diagnosis/1'
    run = doc['runs'][0]
    assert run['diagnostics']['events'] is not None
    # the renamed key stays for one release as an alias
    assert run['boundaries']['times_s'] == run['boundaries']['times_from_first_sample_s']
    assert len(run['boundaries']['times_s']) == 4


def test_schema_fails_on_renamed_missing_or_unknown_keys(eva_doc: dict) -> None:
    def broken(edit) -> dict:
        doc = copy.deepcopy(eva_doc)
        edit(doc)
        return doc

    run = lambda d: d['runs'][0]
    cases = {
        'renamed': lambda d: run(d)['boundaries'].update(
            times=run(d)['boundaries'].pop('times_from_first_sample_s')
        ),
        'missing run key': lambda d: run(d).pop('complete'),
        'unknown run key': lambda d: run(d).update(completed=True),
        'missing vibration key': lambda d: run(d)['vibration']['y'].pop('max_pkpk_mg'),
        'renamed event key': lambda d: run(d)['diagnostics']['jolts'].append(
            {'axis': 'y', 't_s': 1.0, 'height_m': 0.0, 'amplitude': 1.0, 'snr': 5.0, 'cause': 'rail'}
        ),
        'no schema': lambda d: d.pop('schema'),
        'other version': lambda d: d.update(schema='hsehv.ride/2'),
        'lift key missing': lambda d: d['diagnostics'].pop('rail_events'),
    }
    for name, edit in cases.items():
        doc = broken(edit)
        if 'schema' not in doc:
            doc['schema'] = 'hsehv.ride/1'
            doc['files'] = 'not a list'
        assert errors(doc), name


@pytest.mark.slow
def test_ride_json_of_a_bag(tmp_path: Path) -> None:
    from hsehv_analysis.recordings.bagwriter import write_bag
    from hsehv_analysis.recordings.synthetic import trip

    write_bag(tmp_path / 'bag', trip(fs=256.0, cruise=8.0, seed=3).recording, sound_topic='/car/sound')
    doc = valid(cli_json('hsehv_analysis', str(tmp_path / 'bag'), '--json'))
    assert doc['files'][0]['format'] and doc['runs']
    # a file that cannot be read is still a valid document (exit 2, its error said)
    bad = run_module('hsehv_analysis', str(tmp_path / 'missing.mcap'), '--json')
    assert bad.returncode == 2
    valid(json.loads(bad.stdout))


@pytest.mark.slow
def test_diagnosis_json_of_the_otis_rides() -> None:
    files = [OTIS / 'otis_up_1022.txt', OTIS / 'otis_down_1022.txt']
    if not all(f.is_file() for f in files):
        pytest.skip(f'OTIS recordings absent: {OTIS}')
    doc = valid(cli_json('hsehv_analysis', *map(str, files), '--diagnose', '--json'))
    assert all('noise_floor_mg' in r['diagnostics'] for r in doc['runs'])


@pytest.mark.slow
def test_optimiser_and_simulator_json() -> None:
    doc = valid(cli_json('hsehv_opt', 'evaluate', '--k', '50000', '--c', '3000', '--L', '5'))
    assert doc['schema'] == 'hsehv.evaluate/1'
    doc = valid(cli_json('hsehv_sim', 'evaluate', '--json'))
    assert doc['schema'] == 'hsehv.sim_evaluate/1'
    doc = valid(cli_json('hsehv_opt', 'table2', '--json', '--generations', '20'))
    assert doc['schema'] == 'hsehv.table2/1'
    broken = dict(doc)
    broken['r2'] = broken.pop('r2_train')
    assert errors(broken)


@pytest.mark.slow
def test_control_evaluate_json() -> None:
    doc = valid(
        cli_json(
            'hsehv_control', 'evaluate', '--speed', '5', '--travel', '20', '--controller', 'skyhook', '--json'
        )
    )
    assert doc['schema'] == 'hsehv.control_evaluate/1' and doc['active']['a95_m_s2'] > 0
    broken = dict(doc)
    broken['a95'] = broken.pop('a95_reduction')
    assert errors(broken)


@pytest.mark.slow
def test_control_tune_json() -> None:
    doc = valid(
        cli_json(
            'hsehv_control',
            'tune',
            '--controller',
            'skyhook',
            '--speed',
            '5',
            '--travel',
            '20',
            '--pop-size',
            '4',
            '--generations',
            '1',
            '--json',
        )
    )
    assert doc['schema'] == 'hsehv.control_tune/1' and doc['front']
    assert set(doc['front'][0]) == {'gain', 'a95_m_s2', 'peak_force_n'}
    broken = dict(doc)
    del broken['chosen']
    assert errors(broken)


@pytest.mark.slow
def test_optimise_and_identify_json(tmp_path: Path) -> None:
    from hsehv_analysis.recordings.simride import write_ride
    from hsehv_opt.samples import write_samples
    from hsehv_opt.studies.table2 import load_table2
    from hsehv_sim.car import KLK2
    from hsehv_sim.motion import JerkLimitedTrip
    from hsehv_sim.rail import GuideRailProfile
    from hsehv_sim.ride import simulate_ride

    t2 = load_table2()
    write_samples(tmp_path / 't2.csv', t2.x_si, t2.d1)
    doc = valid(
        cli_json(
            'hsehv_opt',
            'optimise',
            '--samples',
            str(tmp_path / 't2.csv'),
            '--generations',
            '5',
            '--quiet',
            '--json',
            '--surrogate',
            'rsm',
            '--front-limit',
            '3',
        )
    )
    assert doc['schema'] == 'hsehv.optimise/1'
    ride = write_ride(
        simulate_ride(
            KLK2,
            rail=GuideRailProfile(seed=4),
            motion=JerkLimitedTrip(travel=200.0, speed=7.0, direction=1, start_height=3.7),
            seed=4,
        ),
        tmp_path / 'ride.csv',
    )
    out = run_module(
        'hsehv_opt',
        'identify',
        str(ride),
        '--m',
        '1535',
        '--J',
        '8090',
        '--l1',
        '2.8',
        '--l2',
        '3.7',
        '--json',
    )
    assert out.returncode in (0, 2), out.stderr[-2000:]
    doc = valid(json.loads(out.stdout))
    assert doc['schema'] == 'hsehv.identify/1'


def test_ride_quality_json_of_the_demo() -> None:
    """The demo's ride_quality/*.json: a RideQuality message (every field) with its schema name."""
    msgs = pytest.importorskip('hsehv_msgs.msg')
    from hsehv_bringup.report import message_to_dict
    from hsehv_core.schema import RIDE_QUALITY, tagged

    msg = msgs.RideQuality(source='ride.mcap', run_index=2, complete=True, warnings=['a warning'])
    msg.header.frame_id = 'car'
    msg.y.axis = 'y'
    msg.verdict_names = ['max pk-pk y']
    msg.verdict_pass = [True]
    doc = valid(json.loads(json.dumps(tagged(RIDE_QUALITY, message_to_dict(msg)))))
    assert doc['schema'] == 'hsehv.ride_quality/1' and doc['y']['axis'] == 'y'
    doc.pop('samples_dropped')
    assert errors(doc)
