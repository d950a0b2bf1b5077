from pathlib import Path

import pytest

from hsehv_opt.config import OptimiserConfig, default_config_path, from_mapping, load_config
from hsehv_opt.errors import InvalidDesignSpaceError, InvalidInputError


def test_yaml_defaults_equal_dataclass_defaults():
    path = default_config_path()
    assert path.name == 'optimiser.yaml' and path.exists()
    assert load_config(path) == OptimiserConfig()  # every field, so neither can drift


def test_plain_mapping_and_ros_file(tmp_path: Path):
    p = tmp_path / 'a.yaml'
    p.write_text('algorithm: spea2\nseed: 4\nlower: [1.0e5, 600, 6.45]\n')
    cfg = load_config(p)
    assert cfg.algorithm == 'spea2' and cfg.seed == 4 and cfg.lower == (1e5, 600.0, 6.45)
    q = tmp_path / 'b.yaml'
    q.write_text('optimiser:\n  ros__parameters:\n    generations: 7\n')
    assert load_config(q).generations == 7


@pytest.mark.parametrize(
    'text, reason',
    [
        ('bogus: 1\n', 'unknown configuration key'),
        ('population: 2.5\n', 'population'),
        ('use_d3: 3\n', 'use_d3'),
        ('[1, 2]\n', 'mapping'),
        ('a: [\n', 'YAML'),
    ],
)
def test_bad_files(tmp_path: Path, text, reason):
    p = tmp_path / 'bad.yaml'
    p.write_text(text)
    with pytest.raises(InvalidInputError, match=reason):
        load_config(p)
    with pytest.raises(InvalidInputError, match='cannot read'):
        load_config(tmp_path / 'missing.yaml')


@pytest.mark.parametrize(
    'changes, exc, reason',
    [
        ({'lower': (5e5, 500, 6.4), 'upper': (2e5, 5000, 6.7)}, InvalidDesignSpaceError, 'reversed'),
        ({'objective': 'rms'}, InvalidInputError, 'objective'),
        ({'surrogate': 'kriging'}, InvalidInputError, 'surrogate'),
        ({'weight': 1.0}, InvalidInputError, 'lambda'),
        ({'population': 3}, InvalidInputError, 'population'),
        ({'train_samples': 5}, InvalidInputError, 'train_samples'),
        ({'speed': float('inf')}, InvalidInputError, 'finite'),
        ({'r2_threshold': 1.5}, InvalidInputError, 'r2_threshold'),
    ],
)
def test_invalid_configurations_cannot_be_built(changes, exc, reason):
    with pytest.raises(exc, match=reason):
        from_mapping(changes)  # construction validates
