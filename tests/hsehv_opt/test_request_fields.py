"""One description of the optimiser's request: the Optimise service's request and the Optimise
action's goal list the fields of :data:`hsehv_opt.config.REQUEST_FIELDS` (then the node's own), with
the types of the OptimiserConfig fields; the node's parameters and request checks cover each one."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from hsehv_opt.config import REQUEST_FIELDS, REQUEST_NODE_FIELDS, OptimiserConfig

MSGS = Path(__file__).resolve().parents[2] / 'src' / 'hsehv_msgs'
OPT = Path(__file__).resolve().parents[2] / 'src' / 'hsehv_opt'
ROS_TYPE = {
    float: ('float64',),
    int: ('uint32', 'int64'),
    str: ('string',),
    bool: ('bool',),
    tuple: ('float64[3]',),
}


def _request(path: Path) -> list[tuple[str, str]]:
    """(type, name) of the first section of a .srv or .action file."""
    section = path.read_text(encoding='utf-8').split('\n---')[0]
    lines = [line.split('#')[0].split() for line in section.splitlines()]
    return [(parts[0], parts[1]) for parts in lines if len(parts) >= 2]


@pytest.mark.parametrize('path', [MSGS / 'srv' / 'Optimise.srv', MSGS / 'action' / 'Optimise.action'])
def test_service_and_action_carry_the_config_fields(path):
    fields = _request(path)
    assert [name for _, name in fields] == [*REQUEST_FIELDS, *REQUEST_NODE_FIELDS]
    defaults = OptimiserConfig()
    for ros_type, name in fields[: len(REQUEST_FIELDS)]:
        assert ros_type in ROS_TYPE[type(getattr(defaults, name))], (path.name, name, ros_type)


def test_request_fields_are_config_fields_parameters_and_yaml_keys():
    names = {f.name for f in dataclasses.fields(OptimiserConfig)}
    assert set(REQUEST_FIELDS) <= names
    yaml_keys = set(
        yaml.safe_load((OPT / 'config' / 'optimiser.yaml').read_text())['optimiser']['ros__parameters']
    )
    assert set(REQUEST_FIELDS) <= yaml_keys


def test_node_specs_and_request_checks_come_from_the_config():
    pytest.importorskip('rclpy')
    from hsehv_opt.nodes import optimiser as node

    specs = {s.name for s in node.SPECS}
    assert set(REQUEST_FIELDS) <= specs
    handled = {
        *node.REQUEST_FLOATS,
        *node.REQUEST_INTS,
        *node.REQUEST_STRINGS,
        'lower',
        'upper',
        'seed',
        'coupled_frequencies',
        'use_d3',
    }
    assert handled == set(REQUEST_FIELDS)


def test_the_node_checks_car_ranges_from_the_simulators_table():
    pytest.importorskip('rclpy')
    from hsehv_opt.nodes import optimiser as node
    from hsehv_sim.car import CAR_RANGES
    from hsehv_sim.nodes.simulator import DESIGN

    assert {s.name: (s.low, s.high) for s in DESIGN} == CAR_RANGES
    spec = {s.name: (s.low, s.high) for s in node.SPECS}
    assert (spec['mass'], spec['inertia'], spec['lower_shoe_distance'], spec['rated_load']) == (
        CAR_RANGES['m'],
        CAR_RANGES['J'],
        CAR_RANGES['l2'],
        CAR_RANGES['load'],
    )
    assert (node.K_RANGE, node.C_RANGE) == (CAR_RANGES['k'], CAR_RANGES['c'])
