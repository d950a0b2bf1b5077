"""Bag repair on the `mcap` package: cut zstd chunks, metadata.yaml by PyYAML, no rosbags internals."""

from __future__ import annotations

import ast
from io import StringIO
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader
from ruamel.yaml import YAML

from hsehv_analysis.recordings.bagreader import BagSource
from hsehv_analysis.recordings.typestore import IMU, make_message, typestore
from hsehv_analysis.repair import CrashedBag, repair

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / 'src' / 'hsehv_analysis' / 'hsehv_analysis'
QOS = Qos(
    QosHistory.KEEP_LAST,
    10000,
    QosReliability.RELIABLE,
    QosDurability.VOLATILE,
    QosTime(0, 0),
    QosTime(0, 0),
    QosLiveliness.AUTOMATIC,
    QosTime(0, 0),
    avoid_ros_namespace_conventions=False,
)
QOS_TEXT = (
    '- history: 1\n  depth: 10000\n  reliability: 1\n  durability: 2\n'
    '  deadline:\n    sec: 0\n    nsec: 0\n  lifespan:\n    sec: 0\n    nsec: 0\n'
    '  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
    '  avoid_ros_namespace_conventions: false'
)


def _imported(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def test_repair_reads_mcap_with_the_mcap_package_and_no_rosbags_internals() -> None:
    files = [PACKAGE / 'repair.py', *sorted((PACKAGE / 'recordings' / 'repair').glob('*.py'))]
    imported = set().union(*(_imported(f) for f in files))
    assert any(n == 'mcap' or n.startswith('mcap.') for n in imported), imported
    internal = {n for n in imported if n.startswith(('rosbags.rosbag2.', 'ruamel'))}
    assert internal <= {'rosbags.rosbag2.errors'}, internal
    assert all(len(f.read_text().splitlines()) <= 700 for f in files)


def _zstd_bag_left_by_a_crash(folder: Path, n: int) -> bytes:
    """An MCAP written with zstd chunks, never finished (no summary, no footer), as its bytes."""
    ts = typestore()
    text, _ = ts.generate_msgdef(IMU, ros_version=2)
    folder.mkdir()
    stream = (folder / 'live.mcap').open('wb')
    w = Writer(stream, chunk_size=4096, compression=CompressionType.ZSTD)
    w.start(profile='ros2', library='test')
    sid = w.register_schema(IMU, 'ros2msg', text.encode())
    cid = w.register_channel('/car/imu', 'cdr', sid, {'offered_qos_profiles': QOS_TEXT})
    for i in range(n):
        raw = bytes(
            ts.serialize_cdr(make_message(IMU, 1_000_000_000 + i * 1_000_000, 0.0, float(i), 0.0, 'car'), IMU)
        )
        w.add_message(cid, log_time=1_000_000_000 + i * 1_000_000, data=raw, publish_time=0, sequence=i)
    stream.flush()
    data = (folder / 'live.mcap').read_bytes()
    stream.close()
    return data


@pytest.mark.parametrize('keep', [1.0, 0.9, 0.61])
def test_zstd_bag_cut_by_a_crash_read_then_repaired(tmp_path: Path, keep: float) -> None:
    data = _zstd_bag_left_by_a_crash(tmp_path / 'w', 3000)
    bag = tmp_path / 'cut'
    bag.mkdir()
    (bag / 'cut.mcap').write_bytes(data[: int(len(data) * keep)])
    with CrashedBag(bag) as crashed:
        read = [raw for _, _, raw in crashed.messages()]
        assert crashed.connections[0].ext.offered_qos_profiles == [QOS]
    values = [typestore().deserialize_cdr(raw, IMU).linear_acceleration.y for raw in read]
    assert len(values) > 100
    assert values == [float(k) for k in range(len(values))]  # a prefix: the complete chunks
    result = repair(bag)
    assert result.messages == len(values)
    with Reader(bag) as reader:
        assert reader.message_count == len(values)
        assert reader.connections[0].ext.offered_qos_profiles == [QOS]
        got = [typestore().deserialize_cdr(raw, IMU).linear_acceleration.y for _, _, raw in reader.messages()]
    assert got == values
    with (bag / 'cut.mcap').open('rb') as f:  # the mcap package's own reader, by the new summary
        summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == len(values)
        assert sum(1 for _ in make_reader(f).iter_messages()) == len(values)
    assert [float(v) for r in BagSource(bag).chunks() for v in r.y] == values


def test_metadata_yaml_by_pyyaml_reads_as_rosbags_reads_it(tmp_path: Path) -> None:
    data = _zstd_bag_left_by_a_crash(tmp_path / 'w', 500)
    bag = tmp_path / 'b'
    bag.mkdir()
    (bag / 'b.mcap').write_bytes(data)
    repair(bag)
    text = (bag / 'metadata.yaml').read_text()
    ours = yaml.safe_load(text)
    assert YAML(typ='safe').load(StringIO(text)) == ours  # rosbags loads it with ruamel: the same document
    info = ours['rosbag2_bagfile_information']
    with Reader(bag) as reader:
        assert reader.message_count == info['message_count']
        assert [c.topic for c in reader.connections] == ['/car/imu']
        assert reader.connections[0].ext.offered_qos_profiles == [QOS]
        assert (
            reader.connections[0].digest
            == info['topics_with_message_count'][0]['topic_metadata']['type_description_hash']
        )
    assert info['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'][0]['history'] == (
        'keep_last'
    )


def test_a_record_whose_field_runs_past_its_end_ends_the_readable_part(tmp_path: Path) -> None:
    from mcap.records import Header

    from hsehv_analysis.recordings.repair.mcap_scan import record_bytes, scan_mcap

    head = b'\x89MCAP0\r\n' + record_bytes(Header(profile='ros2', library='test'))
    # a schema record whose data claims 100 bytes where 5 are left: not a schema, though its length fits
    content = (1).to_bytes(2, 'little') + b''.join(len(t).to_bytes(4, 'little') + t for t in (b'a', b'b'))
    content += (100).to_bytes(4, 'little') + b'xxxxx'
    bad = bytes([0x03]) + len(content).to_bytes(8, 'little') + content
    path = tmp_path / 'bad.mcap'
    path.write_bytes(head + bad + b'\x00' * 64)
    scan = scan_mcap(path)
    assert scan.schemas == {}
    assert scan.end == len(head)  # the readable part ends before the bad record
