"""Issue 16 item 2: nothing read from a file a request names appears in a reply or a node's log.

Readable text files that are not recordings, each holding a marker string where a reader would quote
it (the header row, a header of a phone export, a YAML key of a would-be bag folder), are named in
``~/analyse_bag`` (analyser) and ``~/identify`` and ``ride_path`` of ``~/optimise`` (optimiser), over
DDS. The marker must be absent from every reply and from the node's output and ROS log files; the
command line, run by the file's own reader, still shows the columns.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import run_module

MARKER = 'S3CRET_MARKER_7f3a'


def _files(tmp_path: Path) -> list[Path]:
    header = tmp_path / 'header.csv'
    header.write_text(f'{MARKER}_a,{MARKER}_b\n1,2\n3,4\n')
    phyphox = tmp_path / 'Raw Data.csv'
    phyphox.write_text(f'"Time (s)","{MARKER} (m/s^2)"\n0.0,1.0\n0.1,1.0\n')
    cells = tmp_path / 'cells.csv'
    cells.write_text(f't,x,y,z\n0.0,0.1,0.2,9.8\n0.1,{MARKER},0.2,9.8\n')
    bag = tmp_path / 'not_a_bag'
    bag.mkdir()
    (bag / 'metadata.yaml').write_text(f'{MARKER}: 1\nrosbag2_bagfile_information: {{{MARKER}: [1, 2]}}\n')
    return [header, phyphox, cells, bag]


def _logs(tmp_path: Path, proc) -> str:
    text = proc.output()
    for p in (tmp_path / 'roslog').rglob('*'):
        if p.is_file():
            text += p.read_text(errors='replace')
    return text


def call(node, client, request, timeout: float):
    fut = client.call_async(request)
    assert node.spin_until(fut.done, timeout), 'no reply'
    return fut.result()


@pytest.mark.ros
def test_analyse_bag_never_echoes_what_it_read(start_node, rclpy_node, tmp_path) -> None:
    from hsehv_msgs.srv import AnalyseBag

    files = _files(tmp_path)
    proc = start_node('hsehv_analysis', 'analyser')
    client = rclpy_node.create_client(AnalyseBag, 'analyser/analyse_bag')
    assert client.wait_for_service(timeout_sec=60)
    for path in files:
        reply = call(rclpy_node, client, AnalyseBag.Request(path=str(path)), 60)
        assert not reply.success and str(path) in reply.message, reply.message
        assert MARKER not in reply.message, reply.message
    log = _logs(tmp_path, proc)
    assert MARKER not in log, log[-3000:]


@pytest.mark.ros
def test_optimiser_identify_and_ride_path_never_echo_what_they_read(start_node, rclpy_node, tmp_path) -> None:
    from hsehv_msgs.srv import Identify, Optimise

    files = _files(tmp_path)
    proc = start_node('hsehv_opt', 'optimiser')
    identify = rclpy_node.create_client(Identify, 'optimiser/identify')
    optimise = rclpy_node.create_client(Optimise, 'optimiser/optimise')
    assert identify.wait_for_service(timeout_sec=60) and optimise.wait_for_service(timeout_sec=60)
    for path in files:
        reply = call(rclpy_node, identify, Identify.Request(path=str(path), upper_shoe_distance=2.8), 120)
        assert not reply.success and MARKER not in reply.message, reply.message
        req = Optimise.Request(ride_path=str(path), generations=5, population=8, seed=-1)
        reply = call(rclpy_node, optimise, req, 120)
        assert not reply.success and MARKER not in reply.message, reply.message
    log = _logs(tmp_path, proc)
    assert MARKER not in log, log[-3000:]


@pytest.mark.slow
def test_the_command_line_still_shows_the_columns(tmp_path) -> None:
    header, phyphox, cells, _ = _files(tmp_path)
    proc = run_module('hsehv_analysis', str(header), timeout=300)
    assert proc.returncode != 0 and f'{MARKER}_a, {MARKER}_b' in proc.stderr, proc.stderr
    assert 'no acceleration column found' in proc.stderr
    proc = run_module('hsehv_analysis', str(cells), timeout=300)
    assert proc.returncode != 0 and "column 2 is 'x'" in proc.stderr, proc.stderr
