"""The installed config files and the library defaults tell the same story: the paper's KLK2 car
(:data:`hsehv_sim.car.KLK2`, the one Table 1) and the optimiser's dataclass defaults."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hsehv_opt.config import OptimiserConfig, load_config
from hsehv_sim.car import KLK2, KLK2_RATED_LOAD, KLK2_RATED_SPEED

SRC = Path(__file__).resolve().parents[1] / 'src'


def _params(package: str, name: str, node: str) -> dict:
    return yaml.safe_load((SRC / package / 'config' / name).read_text())[node]['ros__parameters']


def test_simulator_yaml_is_the_klk2():
    p = _params('hsehv_sim', 'simulator.yaml', 'simulator')
    assert {name: p[name] for name in ('m', 'J', 'k', 'c', 'l1', 'l2', 'load')} == KLK2.as_dict()


def test_rail_profile_yaml_fits_the_klk2():
    p = _params('hsehv_sim', 'rail_profile.yaml', 'rail_profile')
    assert (p['shoe_l1'], p['shoe_l2']) == (KLK2.l1, KLK2.l2)
    assert p['motion.speed'] == KLK2_RATED_SPEED
    assert p['motion.start_height'] == KLK2.l2  # lower shoes at height 0 at the start, as eq 13 assumes


def test_optimiser_yaml_is_the_klk2():
    p = _params('hsehv_opt', 'optimiser.yaml', 'optimiser')
    assert (p['mass'], p['inertia'], p['rated_load'], p['lower_shoe_distance'], p['speed']) == (
        KLK2.m,
        KLK2.J,
        KLK2_RATED_LOAD,
        KLK2.l2,
        KLK2_RATED_SPEED,
    )


@pytest.mark.parametrize('field', ['mass', 'inertia', 'rated_load', 'lower_shoe_distance', 'speed'])
def test_a_drifted_yaml_is_noticed(tmp_path, field):
    p = _params('hsehv_opt', 'optimiser.yaml', 'optimiser')
    p[field] = p[field] * 1.01
    path = tmp_path / 'optimiser.yaml'
    path.write_text(yaml.safe_dump({'optimiser': {'ros__parameters': p}}))
    assert load_config(path) != OptimiserConfig()


ANALYSER_TO_SEGMENTER = {
    'still_time': 'still_s',
    'rest_std': 'rest_std',
    'settle_time': 'settle_s',
    'confirm_rest_time': 'confirm_rest_s',
    'jump_time': 'jump_s',
    'max_speed': 'max_speed',
}
"""The analyser's run-detection parameters and the SegmenterOptions fields the node sets from them."""


def test_analyser_yaml_detects_runs_as_the_file_analysis():
    """One rule for live and file analysis (issue 16 item 7: still_time was 0.25 s, still_s 1.0 s)."""
    from hsehv_analysis.iso.runs import SegmenterOptions

    p = _params('hsehv_analysis', 'analyser.yaml', 'analyser')
    library = SegmenterOptions()
    assert {name: p[name] for name in ANALYSER_TO_SEGMENTER} == {
        name: getattr(library, field) for name, field in ANALYSER_TO_SEGMENTER.items()
    }


def test_guide_controller_yaml_is_the_klk2_and_the_library_options():
    from hsehv_control.controllers import CONTROLLERS, make_controller
    from hsehv_control.railmap import RailMap

    p = _params('hsehv_control', 'guide_controller.yaml', 'guide_controller')
    assert {name: p[name] for name in ('m', 'J', 'k', 'c', 'l1', 'l2', 'load')} == KLK2.as_dict()
    rail_map = RailMap(height=[0.0, 1.0], deviation=[[0.0] * 4] * 2)
    for name in CONTROLLERS:
        defaults = type(
            make_controller(name, car=KLK2, dt=p['dt'], force_limit=p['force_limit'], rail_map=rail_map)
        ).defaults
        # every option of the library has its parameter, with the library's default
        assert {k: p.get(f'options.{k}') for k in defaults} == defaults, name


def test_simulator_yaml_actuator_and_sensors_are_the_library_defaults():
    from hsehv_sim.active import actuator, sensors

    p = _params('hsehv_sim', 'simulator.yaml', 'simulator')
    assert (p['force_limit'], p['actuator_delay'], p['actuator_bandwidth']) == (
        actuator.DEFAULT_FORCE_LIMIT,
        actuator.DEFAULT_DELAY_S,
        actuator.DEFAULT_BANDWIDTH_HZ,
    )
    assert (p['sensor_ay_noise'], p['sensor_atheta_noise'], p['sensor_gap_noise']) == (
        sensors.DEFAULT_AY_NOISE,
        sensors.DEFAULT_ATHETA_NOISE,
        sensors.DEFAULT_GAP_NOISE,
    )
    assert p['active'] is False
